"""The dashboard of laps (issue 13), studies and optimisations (issue 14).

Small, fast jobs on the shared served app: laps on the example oval at a 20 m mesh with a
three-speed g-g-V of three ax levels, a 2 x 2 grid study on a 9 x 9 YMD, an optimisation with
a budget of 8. Screenshots under test-output/screenshots/ (20-29-*).
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import ServedApp, screenshot
from tests.browser.test_dashboard import GRAVITY_MPS2, SMALL_GRID

pytestmark = pytest.mark.browser

# The page shows the service's numbers after at most one unit factor (g, km/h, %), so only
# floating-point rounding separates what is plotted from what was computed.
ROUNDING = 1e-12
SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
}
ARB = "suspension.front.arb_roll_stiffness_Nm_per_deg"
BALANCE = "aero.balance_front"


def drawn(page: Page, testid: str, script: str) -> Any:
    """Evaluate `script` (a function of the plot's div) once plotly has drawn the plot."""
    locator = page.locator(f'[data-testid="{testid}"][data-ready="true"]')
    expect(locator).to_have_count(1, timeout=60_000)
    return locator.evaluate(script)


def traces_of(page: Page, testid: str) -> list[dict[str, Any]]:
    data: list[dict[str, Any]] = drawn(
        page,
        testid,
        "gd => gd.data.map(t => ({name: t.name, type: t.type, x: t.x, y: t.y, z: t.z,"
        " mode: t.mode, base: t.base, contours: t.contours, customdata: t.customdata,"
        " symbol: t.marker && t.marker.symbol, dimensions: t.dimensions &&"
        " t.dimensions.map(d => ({label: d.label, values: d.values,"
        " constraintrange: d.constraintrange}))}))",
    )
    return data


def start_and_wait(page: Page, timeout_ms: float = 120_000) -> int:
    """Press Start on the run panel, wait until the job's row says done; its job id."""
    page.locator("#run-start").click()
    row = page.locator(".job-row").first
    expect(row.get_by_test_id("job-status")).to_contain_text("done", timeout=timeout_ms)
    return int(row.get_attribute("data-job-id") or 0)


# --- studies ------------------------------------------------------------------------------------


def test_study_from_the_run_panel_contour_constraints_and_sensitivities(
    page: Page, served_app: ServedApp
) -> None:
    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("study")
    rows = page.get_by_test_id("study-parameter")
    expect(rows).to_have_count(2)
    # A 2 x 2 grid of the front bar (N·m/deg) and the aero balance on a 9 x 9 YMD.
    for n, (low, high) in enumerate((("500", "1300"), ("0,38", "0,46"))):
        rows.nth(n).get_by_label(re.compile(r"min$")).fill(low)
        rows.nth(n).get_by_label(re.compile(r"max$")).fill(high)
        rows.nth(n).get_by_label(re.compile(r"count$")).fill("2")
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    screenshot(page, "20-study-run-panel")
    job_id = start_and_wait(page)
    row = page.locator(".job-row").first
    # Progress counts the analyses: 4 samples, the base and 2 one-at-a-time runs per parameter.
    expect(row.get_by_test_id("job-detail")).to_contain_text("9 of 9 samples")
    job = served_app.get(f"/api/jobs/{job_id}")
    assert job["kind"] == "study"
    spec = job["params"]
    assert [p["path"] for p in spec["parameters"]] == [ARB, BALANCE]
    # The decimal comma was read as a decimal point, not a tenfold value.
    assert spec["parameters"][1]["min"] == pytest.approx(0.38, rel=ROUNDING)
    assert spec["outputs"] == ["max_trim_ay_mps2", "understeer_gradient_deg_per_g"]
    result = served_app.get(f"/api/jobs/{job_id}/result")

    opened = page.get_by_test_id("run-result")
    expect(opened.get_by_test_id("study-contour")).to_have_count(1)
    traces = traces_of(page, "study-contour")
    contour = traces[0]
    assert contour["type"] == "contour"
    samples = result["samples"]
    assert contour["x"] == [s["values"][ARB] for s in samples]
    assert contour["y"] == pytest.approx([s["values"][BALANCE] for s in samples], rel=ROUNDING)
    expected = [s["outputs"]["max_trim_ay_mps2"] / GRAVITY_MPS2 for s in samples]
    assert contour["z"] == pytest.approx(expected, rel=ROUNDING)
    base = next(t for t in traces if t["name"] == "base setup")
    assert base["x"] == [900] and base["y"] == [pytest.approx(0.42)]

    # A constraint on the understeer gradient: its bound is an isoline of that output, and the
    # samples outside it are crossed.
    gradients = sorted(s["outputs"]["understeer_gradient_deg_per_g"] for s in samples)
    bound = (gradients[1] + gradients[2]) / 2
    page.locator("#study-add-constraint").click()
    page.locator("#sc-1-output").select_option("understeer_gradient_deg_per_g")
    page.locator("#sc-1-max").fill(f"{bound:.6f}")
    page.locator("#sc-1-max").dispatch_event("change")
    expect(page.locator('[data-testid="study-contour"][data-ready="true"]')).to_have_count(1)
    page.wait_for_function(
        "() => document.querySelector('[data-testid=study-contour]').data.length > 3"
    )
    traces = traces_of(page, "study-contour")
    line = next(t for t in traces if t["type"] == "contour" and "(max)" in t["name"])
    assert line["contours"]["start"] == pytest.approx(float(f"{bound:.6f}"), rel=1e-12)
    assert line["contours"]["end"] == line["contours"]["start"]
    assert line["z"] == pytest.approx(
        [s["outputs"]["understeer_gradient_deg_per_g"] for s in samples], rel=ROUNDING
    )
    crossed = next(t for t in traces if t["name"] == "samples violating a constraint")
    violating = [s for s in samples if s["outputs"]["understeer_gradient_deg_per_g"] > bound]
    assert len(crossed["x"]) == len(violating) == 2
    screenshot(page, "21-study-contour-constraint")

    # Sensitivities: the tornado bars run from the base output to each end's output.
    bars = traces_of(page, "study-sensitivity")
    tornado = result["sensitivity"]["max_trim_ay_mps2"]["tornado"]
    base_g = result["base"]["outputs"]["max_trim_ay_mps2"] / GRAVITY_MPS2
    low = next(t for t in bars if "low end" in t["name"])
    assert low["base"] == pytest.approx(base_g, rel=ROUNDING)
    assert [base_g + x for x in low["x"]] == pytest.approx(
        [b["low"] / GRAVITY_MPS2 for b in tornado], rel=1e-9
    )
    page.locator("#study-sensitivity-method").select_option("regression")
    page.wait_for_function(
        "() => { const gd = document.querySelector('[data-testid=study-sensitivity]');"
        " return gd && gd.data && gd.data[0].name.startsWith('standardised'); }"
    )
    src = result["sensitivity"]["max_trim_ay_mps2"]["regression"]
    bars = traces_of(page, "study-sensitivity")
    assert bars[0]["x"] == pytest.approx([src["src"][p] for p in src["rank"]], rel=ROUNDING)
    expect(page.get_by_test_id("study-sensitivity-table")).to_contain_text("Anti-roll bar")
    page.get_by_test_id("study-sensitivity").scroll_into_view_if_needed()
    screenshot(page, "22-study-sensitivity")


def test_study_of_three_parameters_parallel_coordinates_and_scatter_matrix(
    page: Page, served_app: ServedApp
) -> None:
    setup_id = served_app.setup_id("RWD GT car")
    spec = {
        "parameters": [
            {"path": ARB, "min": 500, "max": 1300, "count": 2},
            {"path": BALANCE, "min": 0.38, "max": 0.46, "count": 2},
            {"path": "aero.downforce_area_m2", "min": 2.0, "max": 2.4, "count": 2},
        ],
        "design": "grid",
        "analysis": {"kind": "ymd", "params": SMALL_YMD},
        "outputs": ["max_trim_ay_mps2", "understeer_gradient_deg_per_g"],
        "tornado": False,
    }
    job = served_app.post(
        "/api/jobs", {"setup_id": setup_id, "revision": 1, "kind": "study", "params": spec}
    )
    assert served_app.wait_job(job["id"])["status"] == "done"
    result = served_app.get(f"/api/jobs/{job['id']}/result")
    page.goto(f"/#/results/{job['id']}")
    page.locator("#study-output").select_option("understeer_gradient_deg_per_g")
    page.locator("#study-add-constraint").click()
    page.locator("#sc-1-output").select_option("max_trim_ay_mps2")
    page.locator("#sc-1-min").fill("1.12")
    page.locator("#sc-1-min").dispatch_event("change")
    page.wait_for_function(
        "() => { const gd = document.querySelector('[data-testid=study-parcoords]');"
        " return gd && gd.data && gd.data[0].dimensions[3].constraintrange; }"
    )
    parallel = traces_of(page, "study-parcoords")[0]
    dimensions = parallel["dimensions"]
    # Three parameters, then the two outputs in display units.
    assert len(dimensions) == 5
    assert dimensions[2]["values"] == [
        s["values"]["aero.downforce_area_m2"] for s in result["samples"]
    ]
    assert dimensions[3]["values"] == pytest.approx(
        [s["outputs"]["max_trim_ay_mps2"] / GRAVITY_MPS2 for s in result["samples"]], rel=ROUNDING
    )
    assert dimensions[3]["constraintrange"][0] == pytest.approx(1.12)
    matrix = traces_of(page, "study-splom")[0]
    assert matrix["type"] == "splom" and len(matrix["dimensions"]) == 4
    flagged = [s["outputs"]["max_trim_ay_mps2"] / GRAVITY_MPS2 < 1.12 for s in result["samples"]]
    assert matrix["symbol"] == ["x" if f else "circle" for f in flagged]
    # No one-at-a-time runs were asked for; 8 samples > 3 parameters + 1: a regression.
    assert [
        o.get_attribute("value") for o in page.locator("#study-sensitivity-method option").all()
    ] == ["regression"]
    with page.expect_download() as info:
        page.locator(".plot-panel", has=page.get_by_test_id("study-parcoords")).get_by_role(
            "button", name="Export CSV"
        ).click()
    text = Path(info.value.path()).read_text(encoding="utf-8")
    header = next(line for line in text.splitlines() if not line.startswith("#"))
    assert header == (
        f"index,{ARB},{BALANCE},aero.downforce_area_m2,max_trim_ay_mps2,"
        "understeer_gradient_deg_per_g,status"
    )
    assert "# setup: RWD GT car r1" in text
    screenshot(page, "23-study-parallel-coordinates")


def test_study_progress_moves_and_a_cancel_keeps_the_finished_samples(
    page: Page, served_app: ServedApp
) -> None:
    setup_id = served_app.setup_id("FWD touring car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("study")
    page.locator("#study-design").select_option("lhs")
    page.locator("#study-samples").fill("48")
    page.locator("#study-tornado").uncheck()
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#run-start").click()
    row = page.locator(".job-row").first
    # 48 samples and the base run; the count moves before the cancel.
    expect(row.get_by_test_id("job-detail")).to_contain_text(
        re.compile(r"\b[1-9]\d* of 49 samples"), timeout=60_000
    )
    row.get_by_role("button", name="Cancel").click()
    expect(row.get_by_test_id("job-status")).to_contain_text(
        re.compile("cancelled|done"), timeout=60_000
    )
    job_id = int(row.get_attribute("data-job-id") or 0)
    result = served_app.get(f"/api/jobs/{job_id}/result")
    assert result["cancelled"] is True
    statuses = [s["status"] for s in result["samples"]]
    assert "cancelled" in statuses and "done" in statuses
    opened = page.get_by_test_id("run-result")
    expect(opened.get_by_test_id("result-partial")).to_contain_text("Cancelled part way")
    expect(opened.get_by_test_id("study-summary")).to_contain_text(
        f"{statuses.count('cancelled')} not run (cancelled)"
    )
    expect(row.get_by_test_id("open-result")).to_contain_text("partial")


# --- optimisation -------------------------------------------------------------------------------


def test_optimise_from_the_run_panel_history_and_best(page: Page, served_app: ServedApp) -> None:
    gt = served_app.get(f"/api/setups/{served_app.setup_id('RWD GT car')}")["latest"]["setup"]
    created = served_app.post(
        "/api/setups", {"setup": {**copy.deepcopy(gt), "name": "Optimised GT"}, "note": "base"}
    )
    setup_id = created["id"]
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("optimise")
    page.locator("#ymd-speed").fill("160")
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#opt-budget").fill("8")
    # The default constraint: 0.5 <= understeer gradient <= 1.5 deg/g.
    expect(page.locator("#oc-1-output")).to_have_value("understeer_gradient_deg_per_g")
    job_id = start_and_wait(page)
    row = page.locator(".job-row").first
    expect(row.get_by_test_id("job-detail")).to_contain_text("8 of 8 evaluations")
    result = served_app.get(f"/api/jobs/{job_id}/result")
    params = served_app.get(f"/api/jobs/{job_id}")["params"]
    assert params["constraints"] == [
        {"output": "understeer_gradient_deg_per_g", "min": 0.5, "max": 1.5}
    ]
    assert params["parameters"][1]["path"] == ARB
    assert params["parameters"][1]["values"] == [500.0, 900.0, 1300.0]

    traces = traces_of(page, "opt-history")
    evaluations = result["evaluations"]

    def objective_g(e: dict[str, Any]) -> float:
        return float(e["outputs"]["max_trim_ay_mps2"]) / GRAVITY_MPS2

    feasible = next(t for t in traces if t["name"] == "feasible")
    assert feasible["x"] == [e["index"] for e in evaluations if e["feasible"]]
    assert feasible["y"] == pytest.approx(
        [objective_g(e) for e in evaluations if e["feasible"]], rel=ROUNDING
    )
    infeasible = next(t for t in traces if t["name"].startswith("infeasible"))
    assert infeasible["x"] == [
        e["index"]
        for e in evaluations
        if not e["feasible"] and e["outputs"].get("max_trim_ay_mps2")
    ]
    # The best-so-far line is the running maximum of the feasible evaluations.
    line = next(t for t in traces if t["name"].startswith("best feasible so far"))
    running, expected = -math.inf, []
    for e in evaluations:
        if e["feasible"]:
            running = max(running, objective_g(e))
        if running > -math.inf:
            expected.append(running)
    assert line["y"] == pytest.approx(expected, rel=ROUNDING)
    best = result["best"]
    star = next(t for t in traces if t["name"].startswith("best: evaluation"))
    assert star["x"] == [best["index"]] and star["y"] == [pytest.approx(objective_g(best))]

    panel = page.get_by_test_id("opt-best")
    changed = [p for p in (BALANCE, ARB) if best["values"][p] != result["base"]["values"][p]]
    diff = panel.get_by_test_id("opt-best-diff")
    for path in changed:
        expect(diff).to_contain_text(path)
    expect(panel.get_by_test_id("opt-best-constraints")).to_contain_text("holds")
    screenshot(page, "24-optimise-history-best")
