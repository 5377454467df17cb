"""index.html of ``compare --out`` and ``sweep --out``: one page per report, read from disk.

Opened in Debian's Chromium (Playwright) from a ``file://`` URL: every image
loads, the metrics table is there with one row per controller and joint, the
replay is embedded, and the page raises no error.
"""

from __future__ import annotations

import json

import pytest
from _browser import launch_chromium

SCENARIO = """
[robot]
name = "two_link"
gravity = 10.0

[simulation]
duration = 1.0

[[controllers]]
label = "MPC"
kind = "mpc"
w0 = 3.5
zeta = 0.9

[[controllers]]
kind = "lq"
R = "1/150"
"""


@pytest.fixture(scope="module")
def compare_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    scenario = folder / "s.toml"
    scenario.write_text(SCENARIO)
    from twolink_pin.cli import main

    assert main(["compare", str(scenario), "--out", str(folder / "report")]) == 0
    return folder / "report"


@pytest.fixture(scope="module")
def sweep_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    scenario = folder / "s.toml"
    scenario.write_text(SCENARIO)
    from twolink_pin.cli import main

    status = main(["sweep", str(scenario), "--out", str(folder / "sweep"), "--jobs", "1",
                   "--quiet", "--param", "controllers.MPC.w0=2:4:1", "--param",
                   "plant.payload=0,0.5"])  # fmt: skip
    assert status == 0
    return folder / "sweep"


def test_compare_writes_a_page_that_names_every_file(compare_report):
    text = (compare_report / "index.html").read_text(encoding="utf-8")
    for name in ("joint_angles.png", "torques.png", "errors.png", "end_effector.png",
                 "replay.html", "metrics.csv"):  # fmt: skip
        assert f'"{name}"' in text, name
    assert "<table" in text and "effort" in text and "grows with the run" in text
    assert "http://" not in text and "https://" not in text  # nothing from the network


def test_sweep_writes_a_page_with_its_figures_and_worst_case(sweep_report):
    text = (sweep_report / "index.html").read_text(encoding="utf-8")
    assert '"pareto.png"' in text and '"robustness.png"' in text
    assert 'id="worst-case"' in text and "results.csv" in text
    summary = json.loads((sweep_report / "summary.json").read_text())
    assert summary["controllers"]["MPC"]["worst_case"]["over"] == {"plant.payload": [0.0, 0.5]}


def _open(page, path) -> list[str]:
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(path.as_uri())
    page.wait_for_load_state("load")
    return errors


def _broken_images(page) -> list[str]:
    return page.evaluate(
        "Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0))"
        ".map(i => i.src)"
    )


@pytest.mark.browser
def test_pages_load_in_chromium_with_their_images_and_tables(compare_report, sweep_report):
    with launch_chromium() as browser:
        context = browser.new_context(viewport={"width": 1200, "height": 900})
        try:
            page = context.new_page()
            errors = _open(page, compare_report / "index.html")
            assert page.evaluate("document.images.length") == 4
            assert _broken_images(page) == []
            rows = page.evaluate("document.querySelectorAll('#metrics tr').length")
            assert rows == 1 + 2 * 2  # header, then 2 controllers x 2 joints
            assert page.evaluate("document.querySelector('iframe').getAttribute('src')") == (
                "replay.html"
            )
            assert errors == []

            page = context.new_page()
            errors = _open(page, sweep_report / "index.html")
            assert page.evaluate("document.images.length") == 2
            assert _broken_images(page) == []
            assert page.evaluate("document.querySelectorAll('#worst-case tr').length") == 3
            assert errors == []
        finally:
            context.close()
