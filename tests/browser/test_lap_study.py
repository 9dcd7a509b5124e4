"""The dashboard of laps (issue 13), studies and optimisations (issue 14).

Small, fast jobs on the shared served app: laps on the example oval at a 20 m mesh with a
three-speed g-g-V of three ax levels, a 2 x 2 grid study on a 9 x 9 YMD, an optimisation with
a budget of 8. Screenshots under test-output/screenshots/ (20-29-*).

The lap tests and the stored-best test call the backend contract of issues 13 and 14
(`POST /api/tracks`, lap jobs by `track_sha256`, `POST /api/jobs/{id}/best-setup`).
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any

import httpx
import pytest
from playwright.sync_api import Page, expect

from cornerlab.kinds.optimise import EXAMPLE as OPTIMISE_EXAMPLE
from tests.browser.conftest import REPO, ConsoleLog, ServedApp, screenshot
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
    rows = page.locator(".job-row")
    before = rows.count()
    page.locator("#run-start").click()
    # The new job's row comes first once the service has accepted it.
    expect(rows).to_have_count(before + 1)
    row = rows.first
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
    low_end = next(t for t in bars if "low end" in t["name"])
    assert low_end["base"] == pytest.approx(base_g, rel=ROUNDING)
    assert [base_g + x for x in low_end["x"]] == pytest.approx(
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
    page.locator("#study-samples").fill("96")
    page.locator("#study-tornado").uncheck()
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#run-start").click()
    row = page.locator(".job-row").first
    # 96 samples and the base run; the count moves past the base run before the cancel (the
    # samples run in chunks: those in flight at the cancel are not kept).
    expect(row.get_by_test_id("job-detail")).to_contain_text(
        re.compile(r"\b([2-9]|[1-8]\d|9[0-6]) of 97 samples"), timeout=60_000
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


def test_optimise_cancelled_part_way_keeps_its_evaluations(
    page: Page, served_app: ServedApp
) -> None:
    page.goto(f"/#/setups/{served_app.setup_id('RWD GT car')}")
    page.locator("#run-kind").select_option("optimise")
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#opt-budget").fill("200")
    page.locator("#run-start").click()
    row = page.locator(".job-row").first
    # The count moves before the cancel.
    expect(row.get_by_test_id("job-detail")).to_contain_text(
        re.compile(r"\b[1-9]\d* of 200 evaluations"), timeout=60_000
    )
    row.get_by_role("button", name="Cancel").click()
    expect(row.get_by_test_id("job-status")).to_contain_text(
        re.compile("cancelled|done"), timeout=60_000
    )
    job_id = int(row.get_attribute("data-job-id") or 0)
    result = served_app.get(f"/api/jobs/{job_id}/result")
    assert result["stop_reason"] == "cancelled"
    finished = [e for e in result["evaluations"] if e["status"] == "done"]
    assert 0 < len(finished) < 200
    opened = page.get_by_test_id("run-result")
    expect(opened.get_by_test_id("result-partial")).to_contain_text("Cancelled part way")
    expect(row.get_by_test_id("open-result")).to_contain_text("partial")
    feasible = next(t for t in traces_of(page, "opt-history") if t["name"] == "feasible")
    assert feasible["x"] == [e["index"] for e in result["evaluations"] if e["feasible"]]


def test_optimise_best_stored_as_a_new_revision(page: Page, served_app: ServedApp) -> None:
    gt = served_app.get(f"/api/setups/{served_app.setup_id('RWD GT car')}")["latest"]["setup"]
    created = served_app.post(
        "/api/setups", {"setup": {**copy.deepcopy(gt), "name": "Stored-best GT"}, "note": "base"}
    )
    setup_id = created["id"]
    spec = {**copy.deepcopy(OPTIMISE_EXAMPLE), "budget": 8}
    job = served_app.post(
        "/api/jobs", {"setup_id": setup_id, "revision": 1, "kind": "optimise", "params": spec}
    )
    job_id = job["id"]
    assert served_app.wait_job(job_id)["status"] == "done"
    result = served_app.get(f"/api/jobs/{job_id}/result")
    best = result["best"]
    changed = [p for p in (BALANCE, ARB) if best["values"][p] != result["base"]["values"][p]]
    assert changed, "the seeded search moves off the base, so there is something to store"
    page.goto(f"/#/results/{job_id}")
    panel = page.get_by_test_id("opt-best")
    # "Store as new revision": the best setup becomes r2 of the job's setup (best-setup endpoint).
    panel.locator("#store-best-note").fill("for the next run")
    panel.get_by_test_id("store-best").click()
    outcome = panel.get_by_test_id("store-best-result")
    expect(outcome).to_contain_text("Stored as r2 of")
    expect(panel.get_by_test_id("store-best")).to_be_disabled()
    stored = served_app.get(f"/api/setups/{setup_id}/revisions/2")
    for path in (BALANCE, ARB):
        group, *inner, leaf = path.split(".")
        node = stored["setup"][group]
        for key in inner:
            node = node[key]
        assert node[leaf] == pytest.approx(best["values"][path], rel=1e-12)
    assert "for the next run" in stored["note"]
    screenshot(page, "25-optimise-stored-best")
    # Storing it again would add nothing: the service refuses (409).
    again = httpx.post(f"{served_app.url}/api/jobs/{job_id}/best-setup", json={}, timeout=30)
    assert again.status_code == 409, again.text
    outcome.get_by_role("link").click()
    expect(page.get_by_text(re.compile(r"Latest r2 by"))).to_be_visible()


# --- laps ---------------------------------------------------------------------------------------

TRACKS = REPO / "examples" / "tracks"
# A fast lap: a 20 m mesh (69 points on the 1.34 km oval) on a g-g-V of three speeds over the
# lap's range (107-222 km/h on the oval) with three ax levels: seconds of work per lap.
FAST_LAP = {"mesh_m": 20.0, "speeds_kph": [60.0, 140.0, 230.0], "ax_levels": 3}


def upload_track(served_app: ServedApp, path: Path) -> dict[str, Any]:
    """`POST /api/tracks` (multipart, as the dashboard sends it); the stored track."""
    response = httpx.post(
        f"{served_app.url}/api/tracks",
        files={"file": (path.name, path.read_bytes(), "text/csv")},
        timeout=30,
    )
    assert response.status_code in (200, 201), response.text
    track: dict[str, Any] = response.json()
    return track


def lap_jobs(served_app: ServedApp, runs: list[tuple[str, dict[str, Any]]]) -> list[int]:
    """Fast laps of reference setups on stored tracks, run over REST, all queued at once (the
    served app has two workers); their job ids once every one is done."""
    ids = []
    for setup_name, track in runs:
        params = {"track_sha256": track["sha256"], "track_name": track["filename"], **FAST_LAP}
        job = served_app.post(
            "/api/jobs",
            {
                "setup_id": served_app.setup_id(setup_name),
                "revision": 1,
                "kind": "lap",
                "params": params,
            },
        )
        ids.append(int(job["id"]))
    for job_id in ids:
        assert served_app.wait_job(job_id)["status"] == "done"
    return ids


def measured_lap_csv(result: dict[str, Any], path: Path, scale: float = 0.95) -> Path:
    """A logged lap (distance, speed, ay) of a driver at `scale` of the simulated speed."""
    c = result["channels"]
    rows = ["# a made-up logged lap for the browser tests", "distance_m,speed_kph,ay_mps2"]
    for distance, speed, curvature in zip(
        c["distance_m"], c["speed_mps"], c["curvature_1pm"], strict=True
    ):
        v = scale * speed
        rows.append(f"{distance:.3f},{3.6 * v:.4f},{v * v * curvature:.5f}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_lap_from_the_run_panel_map_sectors_measured_and_states(
    page: Page, served_app: ServedApp, console: ConsoleLog, tmp_path: Path
) -> None:
    # Chromium logs the refused upload of the bad track file (a network line, not a script error).
    console.expected.append("status of 422")
    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("lap")
    # A bad file is refused with the service's message, naming the file and its line.
    bad = tmp_path / "bad.csv"
    bad.write_text("distance_m,curvature_1pm\n0,0.01\n10,abc\n", encoding="utf-8")
    page.locator("#lap-track-file").set_input_files(str(bad))
    expect(page.locator("#lap-upload-error")).to_contain_text(re.compile(r"^bad\.csv:3\b"))
    page.locator("#lap-track-file").set_input_files(str(TRACKS / "oval.csv"))
    expect(page.locator("#lap-upload-error")).to_be_hidden()
    summary = page.get_by_test_id("lap-track-summary")
    expect(summary).to_contain_text("centreline")
    expect(summary).to_contain_text("closed, 2 corners, tightest radius 80 m")
    expect(page.locator("#lap-closed")).to_have_value("closed")
    page.locator("#lap-mesh").fill("20")
    page.locator("#lap-speeds").fill("60, 140, 230")
    page.locator("#lap-ax-levels").fill("3")
    screenshot(page, "26-lap-run-panel")
    job_id = start_and_wait(page)
    job = served_app.get(f"/api/jobs/{job_id}")
    result = served_app.get(f"/api/jobs/{job_id}/result")
    track = result["track"]
    assert job["params"]["track_sha256"] == track["sha256"]
    # The result names the track by its file's stem.
    assert track["name"] == "oval" and track["closed"] is True

    opened = page.get_by_test_id("run-result")
    expect(opened.get_by_test_id("lap-time")).to_have_text(f"{result['lap_time_s']:.3f} s")
    sectors = opened.get_by_test_id("lap-sectors").locator("tbody tr")
    expect(sectors).to_have_count(len(result["sectors"]) + 1)
    for n, sector in enumerate(result["sectors"]):
        cells = sectors.nth(n).locator("td")
        assert float(cells.nth(3).text_content() or "nan") == pytest.approx(
            sector["time_s"], rel=1e-4
        )
    speed = traces_of(page, "lap-speed")[0]
    assert speed["x"] == result["channels"]["distance_m"]
    assert speed["y"] == pytest.approx(
        [3.6 * v for v in result["channels"]["speed_mps"]], rel=ROUNDING
    )
    ax = traces_of(page, "lap-accel")[0]
    assert ax["y"] == pytest.approx(
        [a / GRAVITY_MPS2 for a in result["channels"]["ax_mps2"]], rel=ROUNDING
    )
    by_speed = traces_of(page, "lap-map")
    assert by_speed[1]["x"] == result["channels"]["x_m"]
    page.get_by_test_id("lap-map").scroll_into_view_if_needed()
    screenshot(page, "26-lap-view")
    page.locator("#lap-map-colour").select_option("limit")
    page.wait_for_function(
        "() => { const gd = document.querySelector('[data-testid=lap-map]');"
        " return gd && gd.data && gd.data[1].name !== 'speed'; }"
    )
    by_limit = traces_of(page, "lap-map")
    limits = set(result["channels"]["limit"])
    shown = {t["name"] for t in by_limit[1:-1]}
    assert shown == limits
    assert sum(len(t["x"]) for t in by_limit[1:-1]) == len(result["channels"]["x_m"])
    screenshot(page, "27-lap-map-by-limit")

    # The same lap over REST gives the same result, number for number.
    again = served_app.post(
        "/api/jobs",
        {"setup_id": setup_id, "revision": 1, "kind": "lap", "params": job["params"]},
    )
    assert served_app.wait_job(again["id"])["status"] == "done"
    rest = served_app.get(f"/api/jobs/{again['id']}/result")
    assert rest["lap_time_s"] == result["lap_time_s"]
    assert rest["channels"] == result["channels"]

    # A measured lap (uploaded as a logged lap) and the car's state at every point.
    log = measured_lap_csv(result, tmp_path / "driver-95.csv")
    page.locator("#lap-measured-file").set_input_files(str(log))
    expect(page.locator("#lap-measured option:checked")).to_contain_text("driver-95")
    page.locator("#lap-states").check()
    job_id = start_and_wait(page)
    result = served_app.get(f"/api/jobs/{job_id}/result")
    measured = result["measured"]
    expect(opened.get_by_test_id("grip-factor")).to_contain_text(
        f"Fitted grip factor {measured['grip_factor']:.4g}"
    )
    delta = traces_of(page, "lap-delta")
    assert delta[0]["y"] == pytest.approx(measured["delta_time_s"], rel=ROUNDING, abs=1e-12)
    # A driver at 95 % of the speed everywhere ends behind by about 5 % of the lap.
    assert measured["delta_time_s"][-1] > 0
    header = opened.get_by_test_id("lap-sectors").locator("thead")
    expect(header).to_contain_text("measured − simulated [s]")
    states = traces_of(page, "lap-states")
    assert states[0]["y"] == pytest.approx(result["states"]["beta_deg"], rel=ROUNDING)
    loads = traces_of(page, "lap-loads")
    assert loads[0]["y"] == pytest.approx(
        [row[0] for row in result["states"]["fz_N"]], rel=ROUNDING
    )
    expect(opened.get_by_test_id("lap-states-note")).to_contain_text("of the points trimmed")
    screenshot(page, "28-lap-measured-and-states")


def test_open_track_lap_starts_at_the_given_speed(page: Page, served_app: ServedApp) -> None:
    page.goto(f"/#/setups/{served_app.setup_id('RWD GT car')}")
    page.locator("#run-kind").select_option("lap")
    page.locator("#lap-track-file").set_input_files(str(TRACKS / "straight.csv"))
    expect(page.get_by_test_id("lap-track-summary")).to_contain_text("straight")
    # The start speed is asked for only on an open path.
    page.locator("#lap-closed").select_option("closed")
    expect(page.locator("#lap-start-speed")).to_be_hidden()
    page.locator("#lap-closed").select_option("open")
    expect(page.locator("#lap-start-speed")).to_be_visible()
    page.locator("#lap-start-speed").fill("100")
    page.locator("#lap-mesh").fill("20")
    page.locator("#lap-speeds").fill("60, 140, 230")
    page.locator("#lap-ax-levels").fill("3")
    job_id = start_and_wait(page)
    params = served_app.get(f"/api/jobs/{job_id}")["params"]
    assert params["closed"] is False and params["start_speed_kph"] == 100
    result = served_app.get(f"/api/jobs/{job_id}/result")
    assert result["track"]["closed"] is False
    speed = traces_of(page, "lap-speed")[0]
    # The lap starts at the given speed and accelerates down the straight.
    assert speed["y"][0] == pytest.approx(100.0, rel=1e-9)
    assert speed["y"][-1] > speed["y"][0]
    expect(page.get_by_test_id("run-result")).to_contain_text("open from 100 km/h")


def test_lap_comparison_delta_time_sector_deltas_and_track_warning(
    page: Page, served_app: ServedApp
) -> None:
    oval = upload_track(served_app, TRACKS / "oval.csv")
    skidpad = upload_track(served_app, TRACKS / "skidpad.csv")
    gt, fwd, other = lap_jobs(
        served_app, [("RWD GT car", oval), ("FWD touring car", oval), ("RWD GT car", skidpad)]
    )
    results = {j: served_app.get(f"/api/jobs/{j}/result") for j in (gt, fwd)}
    page.goto(f"/#/compare?jobs={gt},{fwd}")
    expect(page.get_by_test_id("conditions-match")).to_contain_text("track oval.csv")
    speed = traces_of(page, "compare-lap-speed")
    assert len(speed) == 2
    # Delta time against the reference (the GT car) at its distances; at the finish line it is
    # the difference of the lap times.
    delta = traces_of(page, "compare-lap-delta")[0]
    difference = results[fwd]["lap_time_s"] - results[gt]["lap_time_s"]
    assert delta["x"][-1] == pytest.approx(results[gt]["track"]["length_m"], rel=ROUNDING)
    assert delta["y"][-1] == pytest.approx(difference, rel=1e-9)
    assert delta["y"][0] == 0
    dspeed = traces_of(page, "compare-lap-dspeed")[0]
    assert dspeed["y"][0] == pytest.approx(
        3.6 * (results[fwd]["channels"]["speed_mps"][0] - results[gt]["channels"]["speed_mps"][0]),
        rel=1e-9,
    )
    table = page.get_by_test_id("lap-sector-deltas")
    lap_row = table.locator("tbody tr").last
    expect(lap_row.locator("td").last).to_contain_text(f"{difference:+.3f}")
    # The touring car is slower: red, marked worse.
    expect(lap_row.locator("td").last).to_have_class(re.compile("worse"))
    screenshot(page, "29-lap-compare")

    # The other car as the reference: the deltas change sign.
    page.get_by_label(re.compile(rf"reference FWD touring car r1 \(#{fwd}\)")).check()
    page.wait_for_function(f"() => location.hash.includes('reference={fwd}')")
    expect(page.get_by_test_id("lap-sector-deltas").locator("tbody tr").last).to_contain_text(
        f"{-difference:+.3f}"
    )

    # A lap on another track: the comparison warns that the tracks differ.
    page.goto(f"/#/compare?jobs={gt},{other}")
    warnings = page.get_by_test_id("condition-warnings")
    expect(warnings.locator('li[data-condition="track"]')).to_have_count(1)
    screenshot(page, "29-lap-compare-other-track")
