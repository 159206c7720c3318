"""Validated parameter dataclasses (docs/model.md §1, §2). Ranges are checked at construction.

Every default reproduces the paper's setting; docs/model.md gives each one's source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from uavai.errors import ParameterError


class AlHourani(NamedTuple):
    """One environment of Al-Hourani, Kandeepan and Lardner, "Optimal LAP Altitude for Maximum
    Coverage" (IEEE WCL 2014), Table I: the S-curve (a, b) of the LoS probability (theta in degrees)
    and the mean excess losses eta_LoS, eta_NLoS (dB) over free space."""

    a: float
    b: float
    eta_los_db: float
    eta_nlos_db: float


#: Al-Hourani's four environments (docs/channel.md, "Al-Hourani's environments").
AL_HOURANI_PRESETS: dict[str, AlHourani] = {
    "suburban": AlHourani(4.88, 0.43, 0.1, 21.0),
    "urban": AlHourani(9.61, 0.16, 1.0, 20.0),
    "dense-urban": AlHourani(12.08, 0.11, 1.6, 23.0),
    "high-rise": AlHourani(27.23, 0.08, 2.3, 34.0),
}
#: 3GPP TR 36.777 aerial-vehicle models (docs/channel.md; uavai.network.channel_3gpp has their formulas).
THREEGPP_MODELS = ("3gpp-rma-av", "3gpp-uma-av", "3gpp-umi-av")
LOS_MODELS = ("mozaffari", *AL_HOURANI_PRESETS, *THREEGPP_MODELS)
#: Where a user's LoS comes from (docs/channel.md, docs/city.md): ``statistical``, the law's probability
#: of the elevation (or distance); ``buildings``, the segment from the user to the UAV against the
#: scenario's building prisms, the law's LoS or NLoS loss for each user (uavai.network.los_buildings).
LOS_SOURCES = ("statistical", "buildings")

#: Upper bounds that keep a drawn scenario within memory (the default means are 25 users and 20 requests):
#: users of one hotspot (``ScenarioParams.users_mean``, a file's ``n_users``) and mean requests per user.
MAX_USERS_PER_HOTSPOT = 10_000
MAX_REQUESTS_MEAN = 1e6
#: Largest side of the area (m), 100,000 km: beyond about 1e154 m the squared distances overflow to inf.
MAX_SIDE_M = 1e8
#: Largest demand of one user (Mbit) and size of one request (Mbit): sums over users stay finite.
MAX_DEMAND_MBIT = 1e12
MAX_REQUEST_MBIT = 1e5
#: Largest time the model computes with (s, about 31.7 million years): one hover time tau_n, one
#: flight leg, an event time, a deadline. Sums over MAX_HOTSPOTS of them stay finite.
MAX_TIME_S = 1e15
#: UAV altitude and speed ranges: beyond them the 3-D distances or flight times leave the float range.
MAX_ALTITUDE_M = 1e6
MIN_SPEED_MPS = 1e-3
MAX_SPEED_MPS = 3e8
#: Largest sigma of the lognormal demand intensity per place (docs/model.md §1b): at 3 the busiest of
#: 100 places has about 300 times the mean's users.
MAX_DEMAND_SIGMA = 3.0
#: Laws of the per-place demand intensity (``ScenarioParams.demand_law``, uavai.network.maps).
DEMAND_LAWS = ("lognormal", "clusters")
#: Largest factor of a place's users in its busy hours (``ScenarioParams.busy_factor``).
MAX_BUSY_FACTOR = 100.0
#: Largest demand intensity of one hotspot in a scenario file (``demand_intensity``).
MAX_DEMAND_INTENSITY = 1000.0
#: Resource-block bandwidth bound (Hz): a user's rate B log2(1 + SNR) stays finite for any finite SNR.
MAX_RB_HZ = 1e12
#: Range of the free-space constant K0 = (4 pi f_c / c)^2 (a finite, positive number either way).
K0_RANGE = (1e-200, 1e200)

#: Sizes a user can ask for (docs/limits.md): hotspots of a scenario, users of a scenario, events of a
#: schedule, training examples, worker processes, test instances per N.
MAX_HOTSPOTS = 100_000
#: Hotspots a route is planned over (solve, plan, mission): the optimizers that work from the coordinates
#: (``ils``, ``default``) hold no N x N array (docs/limits.md).
MAX_ROUTED_HOTSPOTS = 100_000
#: Hotspots of a route planned on the dense (N + 1)^2 distance matrix (``two-opt``, ``exact``'s and the
#: references' inputs, the fleet, planners that need it): 200 MB at 5,000 (docs/limits.md).
MAX_DENSE_HOTSPOTS = 5_000
MAX_USERS = 5_000_000
MAX_EVENTS = 10_000
MAX_EXAMPLES = 100_000
MAX_WORKERS = 64
#: Largest seed (root seeds, planner seeds, ``--seed``): 2^63 - 1, so that every seed fits the int64
#: columns of the results tables (Parquet); a larger one overflowed there.
MAX_SEED = 2**63 - 1
MAX_INSTANCES = 10_000


#: Frames of a mission GIF (``--frames``; docs/limits.md): each one a rendered figure held in memory.
GIF_FRAMES = (2, 500)


def check_int(what: str, value: Any, lo: int = 0, *, error: type[Exception] = ParameterError,
              numpy: bool = False, hi: int | None = None) -> int:
    """``value`` as an ``int``, or ``error("<what> expected an integer >= <lo>, got <value>")``.

    ``what`` starts the message and names the argument, e.g. ``"seed:"`` or ``"ain: max_kicks"``.
    Booleans are refused; numpy integers only with ``numpy=True``. ``hi``: an upper bound too
    (docs/limits.md), then the message says ``in [lo, hi]``.
    """
    kinds = (int, np.integer) if numpy else int
    if (isinstance(value, bool) or not isinstance(value, kinds) or value < lo
            or (hi is not None and value > hi)):
        expected = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise error(f"{what} expected an integer {expected}, got {value!r}")
    return int(value)


def check_counts(what: str, values: Any) -> tuple[int, ...]:
    """``values`` as a non-empty tuple of integers >= 1 (e.g. hotspot counts N), or ParameterError
    ``"<what>: expected positive integers, got <values>"``. Booleans are refused."""
    out = tuple(values)
    if not out or any(not isinstance(n, int) or isinstance(n, bool) or n < 1 for n in out):
        raise ParameterError(f"{what}: expected positive integers, got {values!r}")
    return out


def is_finite_number(value: Any) -> bool:
    """A real number (int or float, not bool) that is finite as a float: an integer too large for a
    float (a JSON literal of 400 digits, say) is not."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def check_range(
    owner: str, name: str, value: Any, lo: float | None = None, hi: float | None = None,
    *, lo_open: bool = False, hi_open: bool = False,
) -> None:
    """Raise :class:`ParameterError` naming ``owner.name``, the expected range and the value."""
    ok = is_finite_number(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ParameterError(
            f"{owner}.{name}: expected a finite number in {left}{lo_s}, {hi_s}{right}, got {value!r}"
        )


class _Params:
    """Mixin: construction from a partial mapping, with unknown keys rejected by name."""

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, where: str | None = None):
        data = dict(data or {})
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(
                f"{where or cls.__name__}: unknown key(s) {', '.join(unknown)};"
                f" expected some of {', '.join(sorted(names))}"
            )
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]


#: The rotary-wing airframe and battery fields of :class:`UAVParams` (docs/energy.md), with their defaults:
#: Zeng, Xu and Zhang, "Energy Minimization for Wireless Communication with Rotary-Wing UAV", IEEE TWC
#: 18(4), 2019, Table I; no battery. A field at its default is left out of ``UAVParams.to_dict`` (files
#: and records of the paper's world are those of before).
AIRFRAME_DEFAULTS: dict[str, float | None] = {
    "weight_n": 20.0, "air_density_kgm3": 1.225, "rotor_radius_m": 0.4, "rotor_area_m2": 0.503,
    "blade_rad_s": 300.0, "rotor_solidity": 0.05, "profile_drag": 0.012, "induced_correction": 0.1,
    "fuselage_drag_ratio": 0.6, "battery_wh": None, "reserve_frac": 0.0,
}
#: Largest battery (Wh): 1 GWh, far beyond any UAV, keeps every energy finite.
MAX_BATTERY_WH = 1e9


@dataclass(frozen=True)
class UAVParams(_Params):
    """The UAV: flight altitude h (m) and constant speed v (m/s); its rotary-wing airframe (Zeng et al.
    2019, Table I: weight W (N), air density rho, rotor radius R, disc area A, blade angular velocity
    Omega, solidity s, profile drag coefficient delta, induced-power correction k, fuselage drag ratio
    d0) and an optional battery (Wh) with the reserve (a fraction of it) kept for landing
    (docs/energy.md)."""

    altitude_m: float = 200.0
    speed_mps: float = 10.0
    weight_n: float = 20.0
    air_density_kgm3: float = 1.225
    rotor_radius_m: float = 0.4
    rotor_area_m2: float = 0.503
    blade_rad_s: float = 300.0
    rotor_solidity: float = 0.05
    profile_drag: float = 0.012
    induced_correction: float = 0.1
    fuselage_drag_ratio: float = 0.6
    battery_wh: float | None = None
    reserve_frac: float = 0.0

    def __post_init__(self) -> None:
        own = "UAVParams"
        check_range(own, "altitude_m", self.altitude_m, 0.0, MAX_ALTITUDE_M, lo_open=True)
        check_range(own, "speed_mps", self.speed_mps, MIN_SPEED_MPS, MAX_SPEED_MPS)
        for name in ("weight_n", "air_density_kgm3", "rotor_radius_m", "rotor_area_m2", "blade_rad_s",
                     "rotor_solidity"):
            check_range(own, name, getattr(self, name), 0.0, 1e6, lo_open=True)
        for name in ("profile_drag", "induced_correction", "fuselage_drag_ratio"):
            check_range(own, name, getattr(self, name), 0.0, 1e3)
        if self.battery_wh is not None:
            check_range(own, "battery_wh", self.battery_wh, 0.0, MAX_BATTERY_WH, lo_open=True)
        check_range(own, "reserve_frac", self.reserve_frac, 0.0, 1.0, hi_open=True)

    def to_dict(self) -> dict[str, Any]:
        """The fields, the airframe and battery ones only where they differ from their defaults."""
        out = super().to_dict()
        for name, default in AIRFRAME_DEFAULTS.items():
            if out[name] == default:
                del out[name]
        return out


@dataclass(frozen=True)
class ChannelParams(_Params):
    """Air-to-ground channel and OFDMA uplink (paper eq. 1 and the gain after it; docs/model.md §1)."""

    carrier_hz: float = 2e9
    light_mps: float = 3e8
    path_loss_exp: float = 2.0
    mu_los_db: float = 3.0
    mu_nlos_db: float = 23.0
    los_model: str = "mozaffari"
    b1: float = 0.36
    b2: float = 0.21
    power_w: float = 1.0
    rb_hz: float = 180e3
    noise_dbm: float = -104.0
    los_source: str = "statistical"

    def __post_init__(self) -> None:
        own = "ChannelParams"
        if self.los_source not in LOS_SOURCES:
            raise ParameterError(f"{own}.los_source: expected one of {', '.join(LOS_SOURCES)}, got"
                                 f" {self.los_source!r}")
        check_range(own, "carrier_hz", self.carrier_hz, 0.0, None, lo_open=True)
        check_range(own, "light_mps", self.light_mps, 0.0, None, lo_open=True)
        check_range(own, "path_loss_exp", self.path_loss_exp, 0.0, 10.0, lo_open=True)
        check_range(own, "mu_los_db", self.mu_los_db, -100.0, 200.0)
        check_range(own, "mu_nlos_db", self.mu_nlos_db, -100.0, 200.0)
        if self.los_model not in LOS_MODELS:
            raise ParameterError(
                f"{own}.los_model: expected one of {', '.join(LOS_MODELS)}, got {self.los_model!r}"
            )
        preset = AL_HOURANI_PRESETS.get(self.los_model)
        if preset is not None and (self.mu_los_db, self.mu_nlos_db) != (3.0, 23.0):
            raise ParameterError(
                f"{own}.mu_los_db, mu_nlos_db = {self.mu_los_db:g}, {self.mu_nlos_db:g} dB with los_model ="
                f" {self.los_model!r}: that environment carries its own excess losses (eta_LoS ="
                f" {preset.eta_los_db:g} dB, eta_NLoS = {preset.eta_nlos_db:g} dB, Al-Hourani et al. 2014,"
                f" Table I); mu_los_db and mu_nlos_db apply to los_model = 'mozaffari' only")
        if self.los_model in THREEGPP_MODELS and ((self.mu_los_db, self.mu_nlos_db) != (3.0, 23.0)
                                                  or self.path_loss_exp != 2.0):
            raise ParameterError(
                f"{own}.los_model = {self.los_model!r}: 3GPP TR 36.777's path loss has its own distance"
                f" terms and no excess losses; path_loss_exp, mu_los_db and mu_nlos_db apply to los_model ="
                f" 'mozaffari' only (got {self.path_loss_exp:g}, {self.mu_los_db:g}, {self.mu_nlos_db:g})")
        check_range(own, "b1", self.b1, 0.0, None)
        check_range(own, "b2", self.b2, 0.0, None)
        check_range(own, "power_w", self.power_w, 0.0, None, lo_open=True)
        check_range(own, "rb_hz", self.rb_hz, 0.0, MAX_RB_HZ, lo_open=True)
        check_range(own, "noise_dbm", self.noise_dbm, -300.0, 100.0)
        ratio = 4.0 * math.pi * (self.carrier_hz / self.light_mps)
        k0 = ratio * ratio if math.isfinite(ratio) else math.inf
        if not K0_RANGE[0] <= k0 <= K0_RANGE[1]:
            raise ParameterError(
                f"{own}.carrier_hz and light_mps: K0 = (4 pi f_c / c)^2 = {k0:g} with f_c ="
                f" {self.carrier_hz:g}, c = {self.light_mps:g}; expected {K0_RANGE[0]:g} <= K0 <="
                f" {K0_RANGE[1]:g}")

    def to_dict(self) -> dict[str, Any]:
        """The fields; ``los_source`` only when it is not ``statistical`` (files and cache keys of the
        paper's world are those of before)."""
        out = super().to_dict()
        if self.los_source == "statistical":
            del out["los_source"]
        return out


@dataclass(frozen=True)
class ScenarioParams(_Params):
    """The world and how scenarios are drawn (docs/model.md §1).

    Hotspot centres are uniform in the area shrunk by ``user_radius_m`` on every side, so that every
    user disk lies inside the area. ``map_seed`` fixes the training and test maps: a world model and
    the test scenarios it is evaluated on must share it.
    """

    width_m: float = 2000.0
    height_m: float = 2000.0
    depot_x: float = 1000.0
    depot_y: float = 1000.0
    n_train_hotspots: int = 50
    n_new_hotspots: int = 50
    map_seed: int = 2024
    users_mean: float = 25.0
    user_radius_m: float = 100.0
    requests_mean: float = 20.0
    request_mbit: float = 20.0
    demand_sigma: float = 0.0
    demand_law: str = "lognormal"
    busy_share: float = 0.0
    busy_factor: float = 3.0
    busy_window_s: float = 1800.0
    busy_horizon_s: float = 7200.0

    def __post_init__(self) -> None:
        own = "ScenarioParams"
        check_range(own, "width_m", self.width_m, 0.0, MAX_SIDE_M, lo_open=True)
        check_range(own, "height_m", self.height_m, 0.0, MAX_SIDE_M, lo_open=True)
        check_range(own, "depot_x", self.depot_x, 0.0, self.width_m)
        check_range(own, "depot_y", self.depot_y, 0.0, self.height_m)
        for name in ("n_train_hotspots", "n_new_hotspots", "map_seed"):
            check_int(f"{own}.{name}:", getattr(self, name))
        if self.n_train_hotspots + self.n_new_hotspots > MAX_HOTSPOTS:
            raise ParameterError(
                f"{own}.n_train_hotspots + n_new_hotspots: expected at most {MAX_HOTSPOTS} hotspots on the"
                f" maps, got {self.n_train_hotspots} + {self.n_new_hotspots}")
        check_range(own, "users_mean", self.users_mean, 0.0, MAX_USERS_PER_HOTSPOT)
        check_range(own, "user_radius_m", self.user_radius_m, 0.0,
                    min(self.width_m, self.height_m) / 2, hi_open=True)
        check_range(own, "requests_mean", self.requests_mean, 0.0, MAX_REQUESTS_MEAN)
        check_range(own, "request_mbit", self.request_mbit, 0.0, MAX_REQUEST_MBIT)
        check_range(own, "demand_sigma", self.demand_sigma, 0.0, MAX_DEMAND_SIGMA)
        if self.demand_law not in DEMAND_LAWS:
            raise ParameterError(f"{own}.demand_law: expected one of {', '.join(DEMAND_LAWS)}, "
                                 f"got {self.demand_law!r}")
        check_range(own, "busy_share", self.busy_share, 0.0, 1.0)
        check_range(own, "busy_factor", self.busy_factor, 0.0, MAX_BUSY_FACTOR, lo_open=True)
        check_range(own, "busy_window_s", self.busy_window_s, 0.0, MAX_TIME_S, lo_open=True)
        check_range(own, "busy_horizon_s", self.busy_horizon_s, self.busy_window_s, MAX_TIME_S)

    def to_dict(self) -> dict[str, Any]:
        """The fields; ``demand_sigma`` and ``demand_law`` only outside the paper's world (sigma > 0),
        and the busy-hours fields only with ``busy_share`` > 0, so that the paper's world keeps the
        keys (cache keys, model headers) it always had."""
        out = super().to_dict()
        if self.demand_sigma == 0.0:
            out.pop("demand_sigma")
            out.pop("demand_law")
        if self.busy_share == 0.0:
            for k in ("busy_share", "busy_factor", "busy_window_s", "busy_horizon_s"):
                out.pop(k)
        return out


@dataclass(frozen=True)
class TSPWPParams(_Params):
    """Weights of the TSPWP objective (paper eq. 2; docs/model.md §2): alpha on km flown, beta on Mbit/s.

    ``budget_s`` is an optional hard bound on the completion time (flight + service).
    """

    alpha: float = 0.9
    beta: float = 0.1
    budget_s: float | None = None

    def __post_init__(self) -> None:
        check_range("TSPWPParams", "alpha", self.alpha, 0.0, 1.0)
        check_range("TSPWPParams", "beta", self.beta, 0.0, 1.0)
        if abs(self.alpha + self.beta - 1.0) > 1e-9:
            raise ParameterError(
                f"TSPWPParams: expected alpha + beta = 1 (eq. 2), got {self.alpha} + {self.beta}"
            )
        if self.budget_s is not None:
            check_range("TSPWPParams", "budget_s", self.budget_s, 0.0, None, lo_open=True)
