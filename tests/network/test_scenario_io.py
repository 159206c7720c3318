"""Scenario files: broken inputs, defaults of a minimal file, exact round trip (docs/scenario.md)."""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from uavai.errors import ScenarioError
from uavai.network.channel import hotspot_sum_rates, service_times_s
from uavai.network.scenario import Scenario, Users, draw_users, random_scenario
from uavai.network.scenario_checks import _plain_user
from uavai.network.scenario_io import (
    DEFAULT_SEED,
    load_scenario,
    load_scenario_document,
    save_scenario,
    scenario_from_dict,
    scenario_schema,
    scenario_to_dict,
)
from uavai.params import LOS_MODELS, ChannelParams, ScenarioParams, UAVParams

DATA = Path(__file__).parent / "data"
BROKEN_DIR = DATA / "broken"

#: How out-of-area errors name the field that sets the area.
W = r" \(the area's width, params\.width_m\)"
H = r" \(the area's height, params\.height_m\)"

#: Every file in tests/network/data/broken/ and the message it must give (after "<path>: ").
BROKEN = {
    "malformed.json": r"not valid JSON: Expecting ',' delimiter at line 4 column 5$",
    "empty.json": r"empty file, expected a JSON object$",
    "not_utf8.json": r"not UTF-8 text \(byte 0xff at offset 0\)$",
    "top_level_list.json": r"expected an object, got a list$",
    "missing_depot.json": r'missing key "depot"$',
    "missing_hotspots.json": r'missing key "hotspots"$',
    "missing_x.json": r'hotspots\[0\]: missing key "x"$',
    "missing_id.json": r'hotspots\[0\]: missing key "id"$',
    "nan_x.json": r"hotspots\[3\]\.x: expected a number in \[0, 2000\]" + W + r", got NaN$",
    "infinity_y.json": r"hotspots\[0\]\.y: expected a number in \[0, 2000\]" + H + r", got -Infinity$",
    "overflow.json": (r"depot\.x: expected a number in \[0, 2000\]" + W
                      + r", got 1e999 \(overflows to infinity\)$"),
    "nan_demand.json": r"hotspots\[0\]\.users\[0\]\.demand_mbit: expected a finite number, got NaN$",
    "string_x.json": r'hotspots\[0\]\.x: expected a number in \[0, 2000\]' + W + r', got "12"$',
    "bool_depot.json": r"depot\.x: expected a number in \[0, 2000\]" + W + r", got true$",
    "null_y.json": r"hotspots\[0\]\.y: expected a number in \[0, 2000\]" + H + r", got null$",
    "numeric_id.json": r"hotspots\[0\]\.id: expected a string, got 7$",
    "empty_id.json": r'hotspots\[0\]\.id: expected a non-empty string, got ""$',
    "depot_id.json": r'hotspots\[0\]\.id: "depot" is reserved for the depot$',
    "duplicate_ids.json": r'hotspots\[2\]\.id: duplicate id "h1" \(first at hotspots\[0\]\)$',
    "duplicate_key.json": r'duplicate key "x" in a JSON object$',
    "outside_x.json": r"hotspots\[0\]\.x: expected a number in \[0, 2000\]" + W + r", got 2500$",
    "outside_small_area.json": r"hotspots\[0\]\.y: expected a number in \[0, 500\]" + H + r", got 600$",
    "depot_outside.json": r"depot\.x: expected a number in \[0, 2000\]" + W + r", got -1$",
    "depot_disagrees.json": r"params\.depot_x: 500 disagrees with depot\.x = 1000; omit it",
    "hotspots_object.json": r"hotspots: expected a list, got an object$",
    "unknown_top_key.json": r'unknown key "hotspot"; expected some of buildings, channel, depot, ',
    "unknown_hotspot_key.json": r'hotspots\[0\]: unknown key "n_user"; expected some of demand_intensity, '
                                r'id, n_users, users',
    "negative_n_users.json": r"hotspots\[0\]\.n_users: expected an integer >= 0, got -3$",
    "huge_integer.json": r"hotspots\[0\]\.x: expected a number in \[0, 2000\]" + W
                         + r", got 111111111111\.\.\. \(5000 digits, overflows to infinity\)$",
    "params_huge_area.json": r"params\.width_m: expected a number <= 1e\+08, got 1e\+308$",
    "params_integer_beyond_float.json": r"params\.user_radius_m: expected a finite number, got 10{36}\.\.\.$",
    "huge_n_users.json": r"hotspots\[0\]\.n_users: expected an integer <= 10000, got 1000000000000$",
    "params_users_mean_huge.json": r"params\.users_mean: expected a number <= 10000, got 1000000000000\.0$",
    "params_requests_mean_huge.json": r"params\.requests_mean: expected a number <= 1e\+06, got 1e\+30$",
    "fractional_n_users.json": r"hotspots\[0\]\.n_users: expected an integer, got 2\.5$",
    "users_and_n_users.json": r"hotspots\[0\]: give users or n_users, not both$",
    "user_no_demand.json": r'hotspots\[0\]\.users\[0\]: missing key "demand_mbit"$',
    "user_negative_demand.json": r"hotspots\[0\]\.users\[0\]\.demand_mbit: expected a number >= 0, got -20$",
    "user_far_outside.json": r"hotspots\[0\]\.users\[0\]\.x: expected a number in \[-100, 2100\] .*got -500$",
    "negative_seed.json": r"seed: expected an integer >= 0, got -1$",
    "string_seed.json": r'seed: expected an integer, got "42"$',
    "bad_version.json": r"version: expected one of 1, 2, got 3$",
    "params_negative_width.json": r"params\.width_m: expected a number > 0, got -3$",
    "params_radius.json": r"params\.user_radius_m: expected a finite number in \[0, 1000\), got 5000$",
    "params_unknown.json": r'params: unknown key "users"; expected some of busy_factor, '
                           r'busy_horizon_s, busy_share, busy_window_s, demand_law, demand_sigma, depot_x, ',
    "channel_los_model.json": r'channel\.los_model: expected one of mozaffari, suburban, .* got "rural"$',
    "channel_unknown.json": r'channel: unknown key "mu_los"; expected some of b1, ',
    "uav_altitude.json": r"uav\.altitude_m: expected a number > 0, got 0$",
    "events_object.json": r"events: expected a list, got an object$",
    "events_nan.json": r"events\[0\]\.time_s: expected a finite number, got NaN$",
}


def test_every_broken_file_is_listed() -> None:
    assert sorted(p.name for p in BROKEN_DIR.iterdir()) == sorted(BROKEN)


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_file_gives_one_line_naming_the_field(name: str) -> None:
    path = BROKEN_DIR / name
    with pytest.raises(ScenarioError, match=BROKEN[name]) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    assert "\n" not in message


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"nope\.json: no such file$"):
        load_scenario(tmp_path / "nope.json")
    with pytest.raises(ScenarioError, match=r"is a directory, expected a scenario file$"):
        load_scenario(tmp_path)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root reads any file")
def test_unreadable_file(tmp_path: Path) -> None:
    path = tmp_path / "locked.json"
    path.write_text((DATA / "valid" / "minimal.json").read_text())
    path.chmod(0)
    with pytest.raises(ScenarioError, match=r"locked\.json: cannot read: permission denied$"):
        load_scenario(path)


def test_permission_denied_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def denied(self: Path, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "open", denied)
    with pytest.raises(ScenarioError, match=r"s\.json: cannot read: permission denied$"):
        load_scenario(tmp_path / "s.json")


def test_python_nan_is_rejected_too() -> None:
    doc = {"depot": {"x": 1000.0, "y": float("nan")}, "hotspots": []}
    with pytest.raises(ScenarioError,
                       match=r"^mine: depot\.y: expected a number in \[0, 2000\]" + H + r", got NaN$"):
        scenario_from_dict(doc, source="mine")


# ------------------------------------------------------------------------------------------ defaults


def test_minimal_file_takes_the_documented_defaults() -> None:
    s = load_scenario(DATA / "valid" / "minimal.json")
    assert s.ids == ("north", "east", "south-west")
    np.testing.assert_array_equal(s.depot, [1000.0, 1000.0])
    np.testing.assert_array_equal(s.centres, [[1000, 1800], [1800, 1000], [300, 250]])
    assert s.params == ScenarioParams() and s.uav == UAVParams() and s.channel == ChannelParams()
    assert s.seed == DEFAULT_SEED == 0
    # Users: draw_users over the hotspots in file order, with default_rng(DEFAULT_SEED).
    expect = draw_users(s.centres, np.random.default_rng(0), ScenarioParams())
    np.testing.assert_array_equal(s.users.xy, expect.xy)
    np.testing.assert_array_equal(s.users.hotspot, expect.hotspot)
    np.testing.assert_array_equal(s.users.demand_mbit, expect.demand_mbit)
    assert np.all(s.user_counts >= 1)
    assert np.all(s.sum_rate_mbps > 0)


def _doc(**extra) -> dict:
    return {"depot": {"x": 1000, "y": 1000},
            "hotspots": [{"id": "a", "x": 500, "y": 500}, {"id": "b", "x": 1500, "y": 700}], **extra}


def test_seed_in_the_file_draws_the_users() -> None:
    a1, a2 = scenario_from_dict(_doc(seed=5)), scenario_from_dict(_doc(seed=5))
    b = scenario_from_dict(_doc(seed=6))
    np.testing.assert_array_equal(a1.users.xy, a2.users.xy)
    assert a1.seed == 5
    assert not np.array_equal(a1.sum_rate_mbps, b.sum_rate_mbps)


def test_n_users_fixes_the_count_and_zero_means_none() -> None:
    doc = _doc()
    doc["hotspots"][0]["n_users"] = 7
    doc["hotspots"][1]["n_users"] = 0
    s = scenario_from_dict(doc)
    np.testing.assert_array_equal(s.user_counts, [7, 0])
    assert s.sum_rate_mbps[1] == 0.0 and s.service_s[1] == 0.0
    offsets = np.hypot(*(s.users.xy - s.centres[s.users.hotspot]).T)
    assert np.all(offsets <= s.params.user_radius_m)


def test_explicit_users_are_used_as_given() -> None:
    doc = _doc(uav={"altitude_m": 150})
    doc["hotspots"][0]["users"] = [{"x": 500, "y": 500, "demand_mbit": 400},
                                   {"x": 560, "y": 580, "demand_mbit": 100.5}]
    s = scenario_from_dict(doc)
    np.testing.assert_array_equal(s.users.xy[s.users.hotspot == 0], [[500, 500], [560, 580]])
    # The other hotspot is drawn as if it were alone (no count drawn for the explicit one).
    alone = draw_users(s.centres[1:], np.random.default_rng(DEFAULT_SEED), s.params)
    np.testing.assert_array_equal(s.users.xy[s.users.hotspot == 1], alone.xy)
    # R_0 from the channel model directly: two users at 0 m and 100 m from the centre, h = 150 m.
    r0 = hotspot_sum_rates(np.array([[500.0, 500.0], [560.0, 580.0]]), np.array([0, 0]),
                           np.array([[500.0, 500.0]]), 150.0, ChannelParams())
    assert s.sum_rate_mbps[0] == r0[0]
    assert s.service_s[0] == pytest.approx(500.5 / r0[0])


def test_parameters_in_the_file_are_applied() -> None:
    s = load_scenario(DATA / "valid" / "full.json")
    assert s.params.width_m == 500 and s.params.user_radius_m == 50
    assert (s.params.depot_x, s.params.depot_y) == (250, 250)   # params' depot is the file's depot
    assert s.uav == UAVParams(altitude_m=100, speed_mps=15)
    assert s.channel == ChannelParams(los_model="urban")
    np.testing.assert_array_equal(s.user_counts, [2, 3, 3, 0])
    expect = service_times_s(s.demand_mbit, hotspot_sum_rates(
        s.users.xy, s.users.hotspot, s.centres, 100.0, ChannelParams(los_model="urban")))
    np.testing.assert_array_equal(s.service_s, expect)


def test_depot_in_params_may_repeat_the_depot() -> None:
    s = scenario_from_dict(_doc(params={"depot_x": 1000, "depot_y": 1000.0}))
    assert (s.params.depot_x, s.params.depot_y) == (1000, 1000)


def test_empty_hotspot_list_is_a_valid_nothing_to_do_scenario() -> None:
    s = scenario_from_dict({"depot": {"x": 10, "y": 20}, "hotspots": []})
    assert s.n == 0 and s.sum_rate_mbps.shape == (0,) and s.service_s.shape == (0,)
    assert s.seed is None   # nothing was drawn


def test_events_are_kept_raw(tmp_path: Path) -> None:
    _, doc = load_scenario_document(DATA / "valid" / "full.json")
    assert doc["events"] == [{"time_s": 30, "kind": "appear", "hotspot": "e"}]
    s = load_scenario(DATA / "valid" / "full.json")
    save_scenario(tmp_path / "s.json", s, events=doc["events"])
    assert load_scenario_document(tmp_path / "s.json")[1]["events"] == doc["events"]


# ---------------------------------------------------------------------------------------- round trip


def _assert_same(a: Scenario, b: Scenario) -> None:
    np.testing.assert_array_equal(a.depot, b.depot)
    assert a.ids == b.ids
    np.testing.assert_array_equal(a.centres, b.centres)
    for name in ("xy", "hotspot", "demand_mbit"):
        np.testing.assert_array_equal(getattr(a.users, name), getattr(b.users, name))
    assert (a.params, a.uav, a.channel, a.seed) == (b.params, b.uav, b.channel, b.seed)
    np.testing.assert_array_equal(a.sum_rate_mbps, b.sum_rate_mbps)
    np.testing.assert_array_equal(a.service_s, b.service_s)


@pytest.mark.parametrize("n", [1, 20, 100])
def test_round_trip_is_exact(tmp_path: Path, n: int) -> None:
    s = random_scenario(n, seed=n)
    path = tmp_path / "s.json"
    save_scenario(path, s)
    back = load_scenario(path)
    _assert_same(s, back)
    save_scenario(tmp_path / "again.json", back)
    assert (tmp_path / "again.json").read_text() == path.read_text()
    assert json.loads(path.read_text()) == scenario_to_dict(s)


def test_round_trip_of_a_loaded_minimal_file(tmp_path: Path) -> None:
    s = load_scenario(DATA / "valid" / "full.json")
    save_scenario(tmp_path / "s.json", s)
    _assert_same(s, load_scenario(tmp_path / "s.json"))


def test_round_trip_with_users_out_of_hotspot_order(tmp_path: Path) -> None:
    s = random_scenario(12, seed=3).subset([5, 1, 9, 0])   # users no longer sorted by hotspot
    assert np.any(np.diff(s.users.hotspot) < 0)
    save_scenario(tmp_path / "s.json", s)
    back = load_scenario(tmp_path / "s.json")
    order = np.argsort(s.users.hotspot, kind="stable")
    np.testing.assert_array_equal(back.users.xy, s.users.xy[order])
    # Per-hotspot order is kept, so the sums are bit-identical.
    np.testing.assert_array_equal(back.sum_rate_mbps, s.sum_rate_mbps)
    np.testing.assert_array_equal(back.service_s, s.service_s)


def test_hotspot_without_users_round_trips(tmp_path: Path) -> None:
    s = Scenario(np.array([100.0, 100.0]), ("a", "b"), np.array([[10.0, 10.0], [50.0, 60.0]]),
                 Users(np.array([[12.0, 11.0]]), np.array([1]), np.array([40.0])))
    save_scenario(tmp_path / "s.json", s)
    back = load_scenario(tmp_path / "s.json")
    np.testing.assert_array_equal(back.user_counts, [0, 1])
    assert back.seed is None
    # The params' depot becomes the scenario's depot; everything else is kept.
    _assert_same(Scenario(s.depot, s.ids, s.centres, s.users, ScenarioParams(depot_x=100.0, depot_y=100.0)),
                 back)


def test_failed_save_leaves_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    s = random_scenario(3, seed=1)
    save_scenario(path, s)
    before = path.read_text()
    with pytest.raises(ScenarioError, match="cannot write as JSON"):
        save_scenario(path, s, events=[{"time_s": float("nan")}])
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


# -------------------------------------------------------------------------------------------- schema


def test_saved_file_satisfies_the_whole_schema(tmp_path: Path) -> None:
    import jsonschema

    save_scenario(tmp_path / "s.json", random_scenario(10, seed=2), events=[])
    jsonschema.validate(json.loads((tmp_path / "s.json").read_text()), scenario_schema())


def test_schema_parameter_sections_match_the_dataclasses() -> None:
    props = scenario_schema()["properties"]
    for key, cls in (("params", ScenarioParams), ("uav", UAVParams), ("channel", ChannelParams)):
        assert set(props[key]["properties"]) == {f.name for f in fields(cls)}, key
    assert props["channel"]["properties"]["los_model"]["enum"] == list(LOS_MODELS)


def test_fast_user_check_agrees_with_the_schema() -> None:
    import jsonschema

    schema = scenario_schema()
    user_schema = {**schema["$defs"]["user"], "$defs": schema["$defs"]}
    validator = jsonschema.Draft202012Validator(user_schema)
    values = [0, 1.5, -2, True, None, "3", [1], {"a": 1}]
    rng = np.random.default_rng(0)
    keysets = [("x", "y", "demand_mbit"), ("x", "y"), ("x", "y", "demand_mbit", "z"), ("x", "demand_mbit")]
    for _ in range(400):
        keys = keysets[rng.integers(len(keysets))]
        user = {k: values[rng.integers(len(values))] for k in keys}
        assert _plain_user(user) == validator.is_valid(user), user
    assert not _plain_user([1, 2, 3])


# ------------------------------------------------------------------------------------ fast loading


def _users_doc(tmp_path: Path) -> tuple[Path, str]:
    path = tmp_path / "u.json"
    save_scenario(path, random_scenario(6, seed=4), events=[])
    return path, path.read_text()


@pytest.mark.parametrize(("literal", "shown"), [
    ("1e999", r"1e999 \(overflows to infinity\)"),
    ("-4e400", r"-4e400 \(overflows to infinity\)"),
    ("9" * 5000, r"9{12}\.\.\. \(5000 digits, overflows to infinity\)"),
    ("1" + "0" * 400, r"10{36}\.\.\."),
    ("NaN", "NaN"),
])
def test_number_too_large_in_a_user_is_named_as_written(tmp_path: Path, literal: str, shown: str) -> None:
    """Files are parsed by the C parser alone first; a number that overflows (a float literal, an
    integer past Python's conversion limit or past the largest float) sends the file through the exact
    hooks, so the message shows it as written, as before."""
    path, text = _users_doc(tmp_path)
    doc = json.loads(text)
    doc["hotspots"][2]["users"][3]["demand_mbit"] = "@"
    doc["hotspots"][4]["users"][0]["x"] = "@@"
    path.write_text(json.dumps(doc).replace('"@"', literal).replace('"@@"', "1e999"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert re.fullmatch(rf"{re.escape(str(path))}: hotspots\[2\]\.users\[3\]\.demand_mbit: expected a finite"
                        rf" number, got {shown}", str(info.value)), str(info.value)


def test_scans_of_the_view_find_what_scans_of_the_document_find(tmp_path: Path) -> None:
    """Plain user lists are left out of the scans for invalid text and non-finite numbers: on random
    documents with such values in users, hotspots and parameters, the first finding and its path are
    those of the whole document."""
    from uavai.network.scenario_checks import _check_text, _find_non_finite, _schema_view

    _, text = _users_doc(tmp_path)
    rng = np.random.default_rng(7)
    bad = [math.inf, -math.inf, math.nan, 10**400, "\udc00", "ok", 3, True, None]
    found = 0
    for _ in range(1500):
        doc = json.loads(text)
        for _ in range(rng.integers(1, 4)):
            value = bad[rng.integers(len(bad))]
            where = rng.integers(3)
            h = doc["hotspots"][rng.integers(len(doc["hotspots"]))]
            if where == 0 and h["users"]:
                h["users"][rng.integers(len(h["users"]))][["x", "y", "demand_mbit"][rng.integers(3)]] = value
            elif where == 1:
                h[["x", "y", "id"][rng.integers(3)]] = value
            else:
                doc.setdefault("params", {})["width_m"] = value
        view = _schema_view(doc)
        for scan in (_check_text, _find_non_finite):
            whole, fast = next(scan(doc), None), next(scan(view), None)
            assert (whole is None) == (fast is None) and (whole is None or whole[0] == fast[0]), (scan, doc)
            found += whole is not None
    assert found > 1000


def test_fast_load_gives_the_scenario_of_the_exact_parse(tmp_path: Path) -> None:
    """The same scenario, bit for bit, whether the file's numbers go through the C parser alone or
    through the exact hooks (users checked on one array or one by one)."""
    from uavai.network.scenario_json import parse_json

    path, text = _users_doc(tmp_path)
    fast = load_scenario(path)
    exact = scenario_from_dict(parse_json(text, str(path), exact=True), source=str(path))
    assert all(np.array_equal(a, b) for a, b in (
        (fast.depot, exact.depot), (fast.centres, exact.centres), (fast.users.xy, exact.users.xy),
        (fast.users.hotspot, exact.users.hotspot), (fast.users.demand_mbit, exact.users.demand_mbit)))
    assert (fast.ids, fast.params, fast.uav, fast.channel, fast.seed) == (
        exact.ids, exact.params, exact.uav, exact.channel, exact.seed)
    assert fast.users.xy.flags.c_contiguous and fast.users.demand_mbit.flags.c_contiguous


@pytest.mark.parametrize(("hotspot", "user", "key", "value", "message"), [
    (1, 2, "demand_mbit", -1.0, r"hotspots\[1\]\.users\[2\]\.demand_mbit: expected a number >= 0, got -1"),
    (3, 0, "x", -900.0, r"hotspots\[3\]\.users\[0\]\.x: expected a number in \[-100, 2100\] .*got -900\.0$"),
    (0, 1, "y", 5000, r"hotspots\[0\]\.users\[1\]\.y: expected a number in \[-100, 2100\] .*got 5000$"),
])
def test_a_user_out_of_range_is_named_after_the_array_check(tmp_path: Path, hotspot: int, user: int,
                                                            key: str, value: float, message: str) -> None:
    path, text = _users_doc(tmp_path)
    doc = json.loads(text)
    doc["hotspots"][hotspot]["users"][user][key] = value
    doc["hotspots"][5]["users"][0]["x"] = -800.0        # a later problem: the first one is named
    path.write_text(json.dumps(doc))
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)
