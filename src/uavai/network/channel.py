"""Air-to-ground channel and OFDMA uplink sum-rate (paper §2, eq. 1; docs/model.md §1).

Pure functions over numpy arrays; every function is vectorised over users (and hotspots).
The UAV hovers at altitude h over the hotspot centre while it serves the hotspot's users.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from uavai.errors import ParameterError
from uavai.network import channel_3gpp
from uavai.params import AL_HOURANI_PRESETS, THREEGPP_MODELS, ChannelParams

if TYPE_CHECKING:  # pragma: no cover
    from uavai.network.city import Building


def db_to_linear(x_db: np.ndarray | float) -> np.ndarray:
    """10^(x/10)."""
    return np.power(10.0, np.asarray(x_db, dtype=float) / 10.0)


def elevation_deg(horizontal_m: np.ndarray, altitude_m: float) -> np.ndarray:
    """Elevation angle theta (degrees) of the UAV seen from a user at horizontal distance r."""
    return np.degrees(np.arctan2(altitude_m, np.asarray(horizontal_m, dtype=float)))


def los_probability(theta_deg: np.ndarray, params: ChannelParams) -> np.ndarray:
    """P_LoS(theta).

    ``mozaffari``: b1 (theta - 15)^b2 for theta > 15 degrees, 0 below, clipped to [0, 1].
    Al-Hourani environments: 1 / (1 + a exp(-b (theta - a))) (Al-Hourani et al. 2014, eq. 5, Table I).
    """
    theta = np.asarray(theta_deg, dtype=float)
    if params.los_model in THREEGPP_MODELS:
        raise ParameterError(f"los_probability: {params.los_model!r} depends on the distance and height, not"
                             " the elevation alone: uavai.network.channel_3gpp.los_probability")
    if params.los_model == "mozaffari":
        excess = np.clip(theta - 15.0, 0.0, None)
        p = params.b1 * np.power(excess, params.b2)
        p = np.where(theta > 15.0, p, 0.0)
    else:
        a, b = AL_HOURANI_PRESETS[params.los_model][:2]
        p = 1.0 / (1.0 + a * np.exp(-b * (theta - a)))
    return np.clip(p, 0.0, 1.0)


def _k0(params: ChannelParams) -> float:
    """K0 = (4 pi f_c / c)^2 (in range: ChannelParams checks it)."""
    return (4.0 * np.pi * (params.carrier_hz / params.light_mps)) ** 2


def channel_gain(horizontal_m: np.ndarray, altitude_m: float, params: ChannelParams) -> np.ndarray:
    """The mean channel gain of a user at horizontal distance r of the UAV at altitude h.

    ``mozaffari`` (the paper's): g = 1 / (K0 d^a) [P_LoS mu_LoS + P_NLoS mu_NLoS]^-1, the excess losses
    mu averaged in linear units (Mozaffari et al.). Al-Hourani environments: g = 10^(-PL / 10) with
    PL (:func:`path_loss_db`) the excess loss averaged in dB (Al-Hourani et al. 2014, eq. 6).
    K0 = (4 pi f_c / c)^2 and d is the 3-D user-UAV distance.
    """
    r = np.asarray(horizontal_m, dtype=float)
    if params.los_model != "mozaffari":
        return np.power(10.0, -path_loss_db(r, altitude_m, params) / 10.0)
    d = np.hypot(r, altitude_m)
    k0 = _k0(params)
    p_los = los_probability(elevation_deg(r, altitude_m), params)
    mu = p_los * db_to_linear(params.mu_los_db) + (1.0 - p_los) * db_to_linear(params.mu_nlos_db)
    return 1.0 / (k0 * np.power(d, params.path_loss_exp) * mu)


def path_loss_db(horizontal_m: np.ndarray, altitude_m: float, params: ChannelParams) -> np.ndarray:
    """Mean path loss (dB) of a user at horizontal distance r: -10 log10 of :func:`channel_gain`.

    Al-Hourani environments: PL = 10 a log10(d) + 10 log10(K0) + P_LoS eta_LoS + (1 - P_LoS) eta_NLoS
    (Al-Hourani et al. 2014, eq. 6 with a = 2: free space plus the mean excess loss in dB).
    ``mozaffari``: 10 log10(K0 d^a) + 10 log10(P_LoS mu_LoS + P_NLoS mu_NLoS) (the linear mean).
    3GPP aerial models: :func:`uavai.network.channel_3gpp.mean_path_loss_db` (TR 36.777 Tables B-1, B-2).
    """
    r = np.asarray(horizontal_m, dtype=float)
    if params.los_model in THREEGPP_MODELS:
        return channel_3gpp.mean_path_loss_db(params.los_model, r, altitude_m, params.carrier_hz / 1e9)
    d = np.hypot(r, altitude_m)
    p_los = los_probability(elevation_deg(r, altitude_m), params)
    free = 10.0 * params.path_loss_exp * np.log10(d) + 10.0 * np.log10(_k0(params))
    if params.los_model == "mozaffari":
        mu = p_los * db_to_linear(params.mu_los_db) + (1.0 - p_los) * db_to_linear(params.mu_nlos_db)
        return free + 10.0 * np.log10(mu)
    env = AL_HOURANI_PRESETS[params.los_model]
    return free + p_los * env.eta_los_db + (1.0 - p_los) * env.eta_nlos_db


def path_loss_given_db(horizontal_m: np.ndarray, altitude_m: float, los: np.ndarray,
                       params: ChannelParams) -> np.ndarray:
    """Path loss (dB) of each user given its LoS state ``los`` (bool, as the buildings decide it,
    :mod:`uavai.network.los_buildings`): the selected law's LoS or NLoS loss instead of their mean.

    ``mozaffari``: 10 log10(K0 d^a) + mu_LoS or mu_NLoS (dB); Al-Hourani environments: the same free-space
    term + eta_LoS or eta_NLoS (Al-Hourani et al. 2014, eq. 6 with P_LoS 1 or 0); 3GPP aerial models:
    TR 36.777's LoS or NLoS path loss (Table B-2)."""
    r = np.asarray(horizontal_m, dtype=float)
    los = np.broadcast_to(np.asarray(los, dtype=bool), r.shape)
    d = np.hypot(r, altitude_m)
    if params.los_model in THREEGPP_MODELS:
        fc = params.carrier_hz / 1e9
        return np.where(los, channel_3gpp.path_loss_los_db(params.los_model, d, altitude_m, fc),
                        channel_3gpp.path_loss_nlos_db(params.los_model, d, altitude_m, fc))
    free = 10.0 * params.path_loss_exp * np.log10(d) + 10.0 * np.log10(_k0(params))
    if params.los_model == "mozaffari":
        return free + np.where(los, params.mu_los_db, params.mu_nlos_db)
    env = AL_HOURANI_PRESETS[params.los_model]
    return free + np.where(los, env.eta_los_db, env.eta_nlos_db)


def coverage_radius_m(altitude_m: float, max_path_loss_db: float, params: ChannelParams) -> float:
    """Largest horizontal distance R at which a user's path loss (:func:`path_loss_db`) stays within
    ``max_path_loss_db`` with the UAV at ``altitude_m`` (Al-Hourani et al. 2014, eq. 7): 0 when a user
    under the UAV already exceeds it. The path loss grows with r (tested), so R is found by bisection."""
    pl = lambda r: float(path_loss_db(np.array([r]), altitude_m, params)[0])  # noqa: E731
    if pl(0.0) > max_path_loss_db:
        return 0.0
    hi = max(altitude_m, 1.0)
    while pl(hi) <= max_path_loss_db:
        hi *= 2.0
        if hi > 1e9:
            raise ParameterError(f"coverage radius: the path loss stays under {max_path_loss_db:g} dB"
                                 " beyond 1e9 m")
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if pl(mid) <= max_path_loss_db:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-9 * hi:
            break
    return lo


def optimal_elevation_deg(params: ChannelParams) -> float:
    """The elevation angle theta_opt at the edge of the largest coverage disk (Al-Hourani et al. 2014,
    eq. 9): the root in (0, 90) degrees of

        pi tan(theta) / (9 ln 10) + d/dtheta [P_LoS(theta)] (eta_LoS - eta_NLoS) = 0,

    theta in degrees in P_LoS, from R = d cos(theta) at a fixed path loss. Independent of the maximum
    path loss and of the carrier: at every altitude-limited optimum the edge user sees the UAV under
    theta_opt. Al-Hourani environments only (``mozaffari`` averages in linear units: no such form).
    """
    if params.los_model not in AL_HOURANI_PRESETS:
        raise ParameterError(f"optimal_elevation_deg: an Al-Hourani environment"
                             f" ({', '.join(AL_HOURANI_PRESETS)}), got los_model = {params.los_model!r}")
    a, b, eta_los, eta_nlos = AL_HOURANI_PRESETS[params.los_model]

    def slope(theta: float) -> float:       # d ln R / d theta (per degree), R = cos(theta) 10^(...)
        e = math.exp(-b * (theta - a))
        dp = a * b * e / (1.0 + a * e) ** 2
        return (-math.tan(math.radians(theta)) * math.pi / 180.0
                - dp * (eta_los - eta_nlos) * math.log(10) / 20)
    lo, hi = 1e-6, 90.0 - 1e-9              # slope > 0 near 0 (P_LoS rises), -> -inf at 90 degrees
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if slope(mid) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def optimal_altitude_m(max_path_loss_db: float, params: ChannelParams) -> tuple[float, float]:
    """(h_opt, R_opt): the altitude of largest coverage for a maximum path loss and that coverage
    radius (Al-Hourani et al. 2014, eq. 10): the edge user at theta_opt (:func:`optimal_elevation_deg`)
    and path loss ``max_path_loss_db``, so d = 10^((PL_max - 10 log10 K0 - eta(theta_opt)) / 20),
    R = d cos(theta_opt), h = d sin(theta_opt). Free space with a = 2 (Al-Hourani's) only."""
    if params.path_loss_exp != 2.0:
        raise ParameterError(f"optimal_altitude_m: Al-Hourani's free-space term (path_loss_exp = 2), got"
                             f" {params.path_loss_exp:g}")
    theta = optimal_elevation_deg(params)
    env = AL_HOURANI_PRESETS[params.los_model]
    p = float(los_probability(theta, params))
    excess = p * env.eta_los_db + (1.0 - p) * env.eta_nlos_db
    d = 10.0 ** ((max_path_loss_db - 10.0 * math.log10(_k0(params)) - excess) / 20.0)
    t = math.radians(theta)
    return d * math.sin(t), d * math.cos(t)


def noise_power_w(params: ChannelParams) -> float:
    """AWGN power per resource block, sigma^2, in watts (given in dBm)."""
    return float(10.0 ** ((params.noise_dbm - 30.0) / 10.0))


def user_rate_mbps(horizontal_m: np.ndarray, altitude_m: float, params: ChannelParams) -> np.ndarray:
    """One user's rate B_k log2(1 + p_k g_k / sigma^2), in Mbit/s (a term of eq. 1)."""
    g = channel_gain(horizontal_m, altitude_m, params)
    snr = params.power_w * g / noise_power_w(params)
    return params.rb_hz * np.log1p(snr) / np.log(2.0) / 1e6


def user_rate_given_mbps(horizontal_m: np.ndarray, altitude_m: float, los: np.ndarray,
                         params: ChannelParams) -> np.ndarray:
    """One user's rate (a term of eq. 1) given its LoS state (:func:`path_loss_given_db`), Mbit/s."""
    g = np.power(10.0, -path_loss_given_db(horizontal_m, altitude_m, los, params) / 10.0)
    snr = params.power_w * g / noise_power_w(params)
    return params.rb_hz * np.log1p(snr) / np.log(2.0) / 1e6


def hotspot_sum_rates(
    user_xy: np.ndarray,
    user_hotspot: np.ndarray,
    centres: np.ndarray,
    altitude_m: float,
    params: ChannelParams,
    buildings: Sequence[Building] | None = None,
) -> np.ndarray:
    """Sum-rate R_n of every hotspot (eq. 1), Mbit/s, with the UAV over each hotspot centre.

    ``user_xy`` (U, 2), ``user_hotspot`` (U,) the hotspot index of each user, ``centres`` (N, 2).
    A hotspot without users has R_n = 0. With ``params.los_source == "buildings"`` each user's LoS is
    decided by the segment to the UAV against ``buildings`` (required then; :mod:`uavai.network.
    los_buildings`) and its rate uses the law's LoS or NLoS loss (:func:`user_rate_given_mbps`).
    """
    offsets = user_xy - centres[user_hotspot]
    r = np.hypot(offsets[:, 0], offsets[:, 1])
    if params.los_source == "buildings":
        if buildings is None:
            raise ParameterError("channel.los_source = 'buildings': the sum-rates need the scenario's"
                                 " buildings (hotspot_sum_rates(..., buildings=scenario.buildings))")
        from uavai.network.los_buildings import los_of_hotspots

        los = los_of_hotspots(user_xy, user_hotspot, centres, altitude_m, buildings)
        rates = user_rate_given_mbps(r, altitude_m, los, params)
    else:
        rates = user_rate_mbps(r, altitude_m, params)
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
        if params.los_source == "buildings":      # every user may be in LoS or not: both must work
            rate = np.concatenate([user_rate_given_mbps(r, altitude_m, np.ones(len(r), bool), params),
                                   user_rate_given_mbps(r, altitude_m, np.zeros(len(r), bool), params)])
            r = np.concatenate([r, r])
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
