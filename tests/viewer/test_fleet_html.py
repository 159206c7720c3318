"""The mission viewer page of a fleet mission: one UAV entry per UAV, in its colour (docs/fleet.md)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from uavai.cli import main
from uavai.viewer.browser import browser_available, headless_chromium
from uavai.viewer.fleet import HEX


@pytest.fixture
def fleet_page(tmp_path: Path, capsys: pytest.CaptureFixture) -> tuple[Path, dict]:
    scenario, page = tmp_path / "d.json", tmp_path / "f.html"
    assert main(["scenario", "--hotspots", "12", "--seed", "5", "--appear", "3", "--disappear", "2",
                 "--uavs", "3", "--out", str(scenario)]) == 0
    capsys.readouterr()
    assert main(["mission", str(scenario), "--method", "optimizer", "--json", "--html", str(page)]) == 0
    return page, json.loads(capsys.readouterr().out)


def test_page_data_has_every_uav(fleet_page) -> None:
    page, result = fleet_page
    text = page.read_text()
    for k in range(3):
        assert f'"label":"UAV {k}","colour":"{HEX[k]}"' in text
    assert f'"served":{len(result["served"])},"missed":{len(result["missed"])}' in text


@pytest.mark.skipif(not browser_available(), reason="needs chromium, chromium-driver (apt) and selenium")
def test_fleet_page_in_headless_chromium(fleet_page) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    page, result = fleet_page
    with headless_chromium() as driver:
        driver.get(page.resolve().as_uri())
        driver.find_element(By.ID, "play").click()
        time.sleep(1.0)
        driver.find_element(By.ID, "play").click()
        driver.find_element(By.ID, "slider").send_keys(Keys.END)
        count = lambda name: int(driver.find_element(By.ID, f"{name}-count").text)  # noqa: E731
        assert count("served") == len(result["served"]) and count("missed") == len(result["missed"])
        assert driver.find_element(By.ID, "time").text == f"t = {round(result['makespan_s']):,} s"
        errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
        assert errors == []
