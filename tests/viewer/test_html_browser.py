"""The mission viewer in a real headless browser (Debian's chromium + chromedriver via selenium): no
console errors, no network request, the play button and the slider work, and the counts shown at the
end are those of ``uavai mission --json``."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from uavai.cli import main
from uavai.viewer.browser import browser_available, headless_chromium

pytestmark = pytest.mark.skipif(
    not browser_available(), reason="needs chromium, chromium-driver (apt) and selenium (see .ci/run)")


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("viewer")
    scenario, page = tmp / "dyn.json", tmp / "mission.html"
    assert main(["scenario", "--hotspots", "40", "--seed", "0", "--appear", "8", "--disappear", "10",
                 "--users-change", "3", "--out", str(scenario)]) == 0
    return scenario, page


def test_viewer_in_headless_chromium(mission, capsys: pytest.CaptureFixture) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    scenario, page = mission
    capsys.readouterr()
    assert main(["mission", str(scenario), "--method", "optimizer", "--json", "--html", str(page)]) == 0
    result = json.loads(capsys.readouterr().out)
    text = page.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text and "<script src" not in text
    # a served hotspot that vanishes later: the counts must still say served (the GIF once said 32 for 33)
    vanished = {e["hotspot"] for e in result["events"] if e["kind"] == "disappear"}
    later = [v for v in result["visits"] if v["hotspot"] in vanished and any(
        e["kind"] == "disappear" and e["hotspot"] == v["hotspot"] and e["time_s"] > v["depart_s"]
        for e in result["events"])]
    assert later, "the scenario should have a hotspot served before it vanishes"

    from uavai.cli.mission import load_mission_file
    from uavai.mission.simulator import simulate_mission
    from uavai.planners import make_planner
    from uavai.viewer.timeline import mission_lives

    sc, schedule = load_mission_file(str(scenario))
    lives = mission_lives(sc, schedule, simulate_mission(sc, make_planner("optimizer", None), schedule))

    t0 = time.perf_counter()
    with headless_chromium() as driver:
        print(f"browser up in {time.perf_counter() - t0:.1f} s")
        driver.get(page.resolve().as_uri())
        count = lambda name: int(driver.find_element(By.ID, f"{name}-count").text)  # noqa: E731
        assert (count("served"), count("missed")) == (0, 0)
        driver.find_element(By.ID, "play").click()
        time.sleep(1.5)
        assert driver.find_element(By.ID, "time").text != "t = 0 s"
        assert driver.execute_script("return window.uavaiFrameMs.length") > 3
        driver.find_element(By.ID, "play").click()                  # pause
        slider = driver.find_element(By.ID, "slider")
        slider.send_keys(Keys.END)                                   # the slider to the return
        assert slider.get_attribute("value") == "1000"
        assert count("served") == len(result["served"]) and count("missed") == len(result["missed"])
        assert count("pending") == 0
        assert driver.find_element(By.ID, "time").text == f"t = {round(result['completion_time_s']):,} s"
        slider.send_keys(Keys.HOME)
        assert (count("served"), count("missed")) == (0, 0)
        slider.send_keys(Keys.PAGE_UP, Keys.PAGE_UP, Keys.PAGE_UP, Keys.PAGE_UP, Keys.ARROW_RIGHT)
        value = int(slider.get_attribute("value"))
        assert 0 < value < 1000
        expect = lives.counts(value / 1000 * result["completion_time_s"])
        assert [count(k) for k in ("served", "missed", "pending")] == [
            expect["served"], expect["missed"], expect["pending"]]
        assert 0 < count("served") < len(result["served"])
        frames = driver.execute_script("return window.uavaiFrameMs")
        assert max(frames) < 500                                     # generous; 50 ms is benchmarks/viewer.py
        assert driver.execute_script("return performance.getEntriesByType('resource').length") == 0
        errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
        assert errors == []


def test_city_viewer_in_headless_chromium(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A city's page: buildings and zones drawn (the map's pixels hold the zones' colour), the city line
    shown, the users' LoS layer toggled by its box, no console error and no request."""
    from selenium.webdriver.common.by import By

    from uavai.viewer import draw

    scenario, page = tmp_path / "city.json", tmp_path / "city.html"
    assert main(["scenario", "--map", "city", "--hotspots", "12", "--zones", "5", "--area", "600x600",
                 "--altitude", "40", "--out", str(scenario)]) == 0
    assert main(["mission", str(scenario), "--method", "optimizer", "--html", str(page), "--los"]) == 0
    capsys.readouterr()
    zone = [int(draw.ZONE[k:k + 2], 16) for k in (1, 3, 5)]
    los = [int(draw.LOS[k:k + 2], 16) for k in (1, 3, 5)]
    # a copy of the map read back once (reading the page's canvas again and again is a browser warning)
    count = """const m = document.getElementById('map'), copy = document.createElement('canvas');
               copy.width = m.width; copy.height = m.height;
               const g = copy.getContext('2d', {willReadFrequently: true}); g.drawImage(m, 0, 0);
               const d = g.getImageData(0, 0, m.width, m.height).data;
               const c = arguments[0]; let n = 0;
               for (let i = 0; i < d.length; i += 4) {
                 const e = Math.abs(d[i] - c[0]) + Math.abs(d[i + 1] - c[1]) + Math.abs(d[i + 2] - c[2]);
                 if (e < 20) n++; }
               return n;"""
    with headless_chromium() as driver:
        driver.get(page.resolve().as_uri())
        assert "buildings" in driver.find_element(By.ID, "city-text").text
        assert driver.execute_script(count, zone) > 50
        shown = driver.execute_script(count, los)
        assert shown > 20
        driver.find_element(By.ID, "los").click()                       # hide the users' LoS
        assert driver.execute_script(count, los) < shown / 4
        assert driver.execute_script("return performance.getEntriesByType('resource').length") == 0
        errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
        assert errors == []
