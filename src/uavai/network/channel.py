"""Air-to-ground channel and OFDMA uplink sum-rate (paper §2, eq. 1; docs/model.md §1).

Pure functions over numpy arrays; every function is vectorised over users (and hotspots).
The UAV hovers at altitude h over the hotspot centre while it serves the hotspot's users.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from uavai.errors import ParameterError
from uavai.params import AL_HOURANI_PRESETS, ChannelParams


def db_to_linear(x_db: np.ndarray | float) -> np.ndarray:
    """10^(x/10)."""
    return np.power(10.0, np.asarray(x_db, dtype=float) / 10.0)


def elevation_deg(horizontal_m: np.ndarray, altitude_m: float) -> np.ndarray:
    """Elevation angle theta (degrees) of the UAV seen from a user at horizontal distance r."""
    return np.degrees(np.arctan2(altitude_m, np.asarray(horizontal_m, dtype=float)))


def los_probability(theta_deg: np.ndarray, params: ChannelParams) -> np.ndarray:
    """P_LoS(theta).

    ``mozaffari``: b1 (theta - 15)^b2 for theta > 15 degrees, 0 below, clipped to [0, 1].
    Al-Hourani presets: 1 / (1 + a exp(-b (theta - a))).
    """
    theta = np.asarray(theta_deg, dtype=float)
    if params.los_model == "mozaffari":
        excess = np.clip(theta - 15.0, 0.0, None)
        p = params.b1 * np.power(excess, params.b2)
        p = np.where(theta > 15.0, p, 0.0)
    else:
        a, b = AL_HOURANI_PRESETS[params.los_model]
        p = 1.0 / (1.0 + a * np.exp(-b * (theta - a)))
    return np.clip(p, 0.0, 1.0)


def channel_gain(horizontal_m: np.ndarray, altitude_m: float, params: ChannelParams) -> np.ndarray:
    """Probabilistic gain g = 1 / (K0 d^a) [P_LoS mu_LoS + P_NLoS mu_NLoS]^-1 (Mozaffari et al.).

    K0 = (4 pi f_c / c)^2 and d is the 3-D user-UAV distance.
    """
    r = np.asarray(horizontal_m, dtype=float)
    d = np.hypot(r, altitude_m)
    k0 = (4.0 * np.pi * (params.carrier_hz / params.light_mps)) ** 2   # in range: ChannelParams checks it
    p_los = los_probability(elevation_deg(r, altitude_m), params)
    mu = p_los * db_to_linear(params.mu_los_db) + (1.0 - p_los) * db_to_linear(params.mu_nlos_db)
    return 1.0 / (k0 * np.power(d, params.path_loss_exp) * mu)


def noise_power_w(params: ChannelParams) -> float:
    """AWGN power per resource block, sigma^2, in watts (given in dBm)."""
    return float(10.0 ** ((params.noise_dbm - 30.0) / 10.0))


def user_rate_mbps(horizontal_m: np.ndarray, altitude_m: float, params: ChannelParams) -> np.ndarray:
    """One user's rate B_k log2(1 + p_k g_k / sigma^2), in Mbit/s (a term of eq. 1)."""
    g = channel_gain(horizontal_m, altitude_m, params)
    snr = params.power_w * g / noise_power_w(params)
    return params.rb_hz * np.log1p(snr) / np.log(2.0) / 1e6


def hotspot_sum_rates(
    user_xy: np.ndarray,
    user_hotspot: np.ndarray,
    centres: np.ndarray,
    altitude_m: float,
    params: ChannelParams,
) -> np.ndarray:
    """Sum-rate R_n of every hotspot (eq. 1), Mbit/s, with the UAV over each hotspot centre.

    ``user_xy`` (U, 2), ``user_hotspot`` (U,) the hotspot index of each user, ``centres`` (N, 2).
    A hotspot without users has R_n = 0.
    """
    offsets = user_xy - centres[user_hotspot]
    rates = user_rate_mbps(np.hypot(offsets[:, 0], offsets[:, 1]), altitude_m, params)
    return np.bincount(user_hotspot, weights=rates, minlength=len(centres))


#: Points (log-spaced horizontal distances) at which :func:`check_link_budget` evaluates the user rate.
_BUDGET_POINTS = 64


@lru_cache(maxsize=256)
def check_link_budget(altitude_m: float, params: ChannelParams, max_range_m: float) -> None:
    """Raise :class:`ParameterError` unless a user's rate (a term of eq. 1) is finite and > 0 at every
    horizontal distance from 0 to ``max_range_m`` of the UAV (the UAV at ``altitude_m``).

    A parameter combination that overflows the SNR to infinity or underflows the gain to zero makes
    a sum-rate or a hover time non-finite; it is refused here, naming the fields, before any planning.
    """
    r = np.concatenate([[0.0], np.geomspace(1.0, max(float(max_range_m), 1.0), _BUDGET_POINTS - 1)])
    with np.errstate(all="ignore"):
        rate = user_rate_mbps(r, altitude_m, params)
    bad = ~(np.isfinite(rate) & (rate > 0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        fields = ", ".join(f"channel.{name} = {getattr(params, name):g}" for name in
                           ("power_w", "rb_hz", "noise_dbm", "carrier_hz", "light_mps", "path_loss_exp"))
        raise ParameterError(
            f"uav.altitude_m = {altitude_m:g}, {fields}: a user {r[k]:g} m from the hotspot centre would get"
            f" a rate of {float(rate[k]):g} Mbit/s; these parameters must give a finite rate > 0")


def service_times_s(demand_mbit: np.ndarray, sum_rate_mbps: np.ndarray) -> np.ndarray:
    """Hover time tau_n = (total demand of the hotspot's users) / R_n (docs/model.md §1); 0 with no demand."""
    demand = np.asarray(demand_mbit, dtype=float)
    rate = np.asarray(sum_rate_mbps, dtype=float)
    out = np.zeros_like(rate)
    np.divide(demand, rate, out=out, where=rate > 0)
    return out
