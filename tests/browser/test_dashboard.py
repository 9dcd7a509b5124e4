"""The dashboard in a real Chromium against a real `cornerlab serve` (issue 7).

Each test saves a screenshot under test-output/screenshots/.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Browser, Page, expect
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

from tests.browser.conftest import (
    REPO,
    ConsoleLog,
    ServedApp,
    create_token,
    screenshot,
    serve,
)

pytestmark = pytest.mark.browser

GRAVITY_MPS2 = 9.80665
# The page shows the service's numbers after at most one unit factor (g, mm, N/mm, %), so only
# floating-point rounding (a few ulp) separates what is plotted from what was computed.
ROUNDING = 1e-12
# A 9 x 9 grid keeps each YMD job well under a second on the shared 2-core machine.
SMALL_GRID = "9"


def plot_data(page: Page, testid: str) -> list[dict[str, Any]]:
    """The traces plotly drew in a plot (its `data`), once it is drawn."""
    locator = page.locator(f'[data-testid="{testid}"][data-ready="true"]')
    expect(locator).to_have_count(1, timeout=60_000)
    data: list[dict[str, Any]] = locator.evaluate(
        "node => node.data.map(t => ({name: t.name, x: t.x, y: t.y, type: t.type,"
        " customdata: t.customdata, color: t.line && t.line.color, mode: t.mode,"
        " dash: t.line && t.line.dash}))"
    )
    return data


def run_and_compare(page: Page, served_app: ServedApp, timeout_ms: float) -> str:
    """Press "Run and compare" and wait for the comparison; returns its job list "1,2"."""
    before = {job["id"] for job in served_app.get("/api/jobs")["data"]}
    page.locator("#rc-start").click()
    try:
        # A function, not an expression: Playwright evals expressions, which the CSP forbids.
        page.wait_for_function("() => location.hash.includes('jobs=')", timeout=timeout_ms)
    except PlaywrightTimeoutError as exc:
        jobs = [j for j in served_app.get("/api/jobs")["data"] if j["id"] not in before]
        states = [(j["id"], j["status"], j["error"]) for j in jobs]
        raise AssertionError(f"no comparison opened; the jobs: {states}") from exc
    return page.url.split("jobs=")[1]


def test_library_lists_reference_setups_and_is_keyboard_reachable(
    page: Page, served_app: ServedApp
) -> None:
    page.goto("/")
    table = page.get_by_test_id("setup-table")
    for name in ("Formula Student car", "FWD touring car", "RWD GT car"):
        expect(table.get_by_role("link", name=name, exact=True)).to_be_visible()
    # Keyboard only: Tab from the top of the page reaches the first setup and Enter opens it.
    page.locator("body").focus()
    reached = None
    for _ in range(20):
        page.keyboard.press("Tab")
        reached = page.evaluate("document.activeElement.textContent")
        if reached == "Formula Student car":
            break
    assert reached == "Formula Student car"
    page.keyboard.press("Enter")
    expect(page.get_by_role("heading", name="Formula Student car")).to_be_visible()
    expect(page.get_by_test_id("run-panel")).to_be_visible()
    screenshot(page, "01-library-setup")
    page.goto("/#/setups")
    expect(page.get_by_test_id("setup-table")).to_be_visible()
    screenshot(page, "01-library")


def test_create_setup_shows_validation_error_then_saves_si(
    page: Page, served_app: ServedApp, console: ConsoleLog
) -> None:
    # The browser logs the service's 422 answer as a failed resource: that one is the test.
    console.expected.append("status of 422")
    source = served_app.setup_id("RWD GT car")
    page.goto(f"/#/edit/new?from={source}")
    editor = page.get_by_test_id("setup-editor")
    expect(editor).to_be_visible()
    name = "Wet <b>setup</b> <img src=x onerror=alert(1)>"
    page.locator("#field-name").fill(name)
    page.locator("#field-notes").fill("Softer front for the rain #wet #qualifying")
    # Engineering units on screen: 175 N/mm is stored as 175000 N/m, 45 mm as 0.045 m.
    page.locator("#field-suspension-front-spring_rate_N_per_m").fill("175")
    page.locator("#field-suspension-front-roll_centre_height_m").fill("45")
    page.locator("#field-suspension-front-motion_ratio").fill("0")
    # Immediate: the service's check runs while typing, before any save.
    error = page.locator("#field-suspension-front-motion_ratio-error")
    expect(error).to_contain_text("must be > 0 (got 0)")
    page.locator("#save-author").fill("browser test")
    page.locator("#save-note").fill("rain setup")
    page.locator("#save-setup").click()
    # The save is refused too and the editor stays open with the message beside the field.
    expect(page.locator("#status")).to_contain_text("rejected")
    assert "#/edit/new" in page.url
    expect(error).to_be_visible()
    expect(error).to_contain_text("must be > 0 (got 0)")
    expect(page.locator("#field-suspension-front-motion_ratio")).to_have_attribute(
        "aria-invalid", "true"
    )
    expect(page.locator("#editor-errors")).to_contain_text("suspension.front.motion_ratio")
    screenshot(page, "02-editor-validation-error")

    page.locator("#field-suspension-front-motion_ratio").fill("0.85")
    page.locator("#save-setup").click()
    heading = page.get_by_role("heading", level=2)
    expect(heading).to_contain_text("Wet <b>setup</b>")
    # Rendered as text: no element came out of the user's markup.
    assert page.locator("main img, main h2 b").count() == 0
    expect(page.locator(".tag", has_text="wet")).to_be_visible()
    screenshot(page, "02-setup-created")

    stored = served_app.get(f"/api/setups/{served_app.setup_id(name)}")
    front = stored["latest"]["setup"]["suspension"]["front"]
    # Display -> SI is one division, so these are the nearest doubles: compare tightly.
    assert front["spring_rate_N_per_m"] == pytest.approx(175_000.0, rel=ROUNDING)
    assert front["roll_centre_height_m"] == pytest.approx(0.045, rel=ROUNDING)
    assert front["motion_ratio"] == pytest.approx(0.85, rel=ROUNDING)
    # Untouched fields keep their SI value bit for bit.
    original = served_app.get(f"/api/setups/{source}")["latest"]["setup"]
    assert stored["latest"]["setup"]["mass"] == original["mass"]
    assert stored["latest"]["author"] == "browser test"

    # Inside plotly (legend, hover templates) the name stays text too.
    job = served_app.post(
        "/api/jobs",
        {
            "setup_id": stored["id"],
            "kind": "ymd",
            "params": {
                "speed_kph": 80,
                "beta_deg": {"start": -4, "stop": 4, "count": 3},
                "steer_deg": {"start": -4, "stop": 4, "count": 3},
            },
        },
    )
    assert served_app.wait_job(job["id"])["status"] == "done"
    page.goto(f"/#/results/{job['id']}")
    plot_data(page, "ymd-plot")
    expect(page.locator('[data-testid="ymd-plot"] .legend')).to_contain_text("Wet <b>setup</b>")
    assert page.locator("main img, main svg b").count() == 0


def test_run_ymd_and_see_plot_with_traces(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#ymd-speed").fill("100")
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()

    traces = plot_data(page, "ymd-plot")
    names = [t["name"] for t in traces]
    iso_beta = [t for t in traces if "β =" in t["name"]]
    iso_steer = [t for t in traces if "δ =" in t["name"]]
    assert len(iso_beta) == 9 and len(iso_steer) == 9
    assert any("trim line" in n for n in names)
    assert any("max trimmed ay" in n for n in names)

    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    # Iso-β line k plots ay/g of grid row k against the steer angles; same numbers to 1e-12.
    for k, trace in enumerate(iso_beta):
        expected = [a / GRAVITY_MPS2 for a in result["points"]["ay_mps2"][k]]
        assert trace["x"] == pytest.approx(expected, rel=ROUNDING, abs=1e-15)
        assert trace["y"] == pytest.approx(
            result["points"]["yaw_moment_coefficient"][k], rel=ROUNDING
        )
    # Hover state: β, δ, ay, N, roll, u and Fz, α, κ of the four wheels.
    first = iso_beta[0]["customdata"][0]
    assert len(first) == 6 + 3 * 4
    assert first[6:10] == pytest.approx(result["wheels"]["fz_N"][0][0], rel=ROUNDING)
    assert first[10:14] == pytest.approx(result["wheels"]["alpha_deg"][0][0], rel=ROUNDING)
    assert first[14:18] == pytest.approx(result["wheels"]["kappa"][0][0], rel=ROUNDING, abs=1e-15)

    # Hovering a point (through plotly's own hover) shows its wheel state.
    page.locator('[data-testid="ymd-plot"]').evaluate(
        "gd => Plotly.Fx.hover(gd, [{curveNumber: 0, pointNumber: 4}])"
    )
    hover = page.locator('[data-testid="ymd-plot"] .hoverlayer')
    expect(hover).to_contain_text("Fz [N]: FL")
    expect(hover).to_contain_text("κ: FL")
    annotation = page.locator('[data-testid="ymd-plot"] .annotation-text').first.text_content()
    assert annotation is not None and "Max trimmed ay" in annotation
    max_trim_g = result["metrics"]["max_trim_ay_mps2"] / GRAVITY_MPS2
    # Shown to 4 significant digits.
    assert f"{max_trim_g:.4g}" in annotation
    expect(page.get_by_test_id("metrics")).to_contain_text("Understeer gradient")
    screenshot(page, "03-ymd-viewer")

    with page.expect_download() as download_info:
        page.locator(".plot-panel", has=page.get_by_test_id("ymd-plot")).get_by_role(
            "button", name="Export CSV"
        ).click()
    csv_text = open(download_info.value.path(), encoding="utf-8").read()
    lines = csv_text.strip().split("\n")
    header, *rows = [line for line in lines if not line.startswith("#")]
    # Issue 15 changed the export on purpose: one naming style (the SI-suffix names of the
    # result JSON; was "trace,ay [g],C_N = N / (m·g·L) [-],beta_deg,..."), a metadata header,
    # and each grid point once (was 2 * 9 * 9 rows: every point on its iso-β and iso-δ line).
    assert header.startswith("trace,ay_g,yaw_moment_coefficient")
    assert "fz_N_FL" in header
    assert len([r for r in rows if "β =" in r or "δ =" in r]) == 9 * 9
    assert "# setup: RWD GT car r1" in lines[1]

    with page.expect_download() as png_info:
        page.locator(".plot-panel", has=page.get_by_test_id("ymd-plot")).get_by_role(
            "button", name="Export PNG"
        ).click()
    png = png_info.value
    assert png.suggested_filename == "ymd-RWD_GT_car_r1.png"
    with open(png.path(), "rb") as handle:
        assert handle.read(8) == b"\x89PNG\r\n\x1a\n"


def test_compare_two_reference_setups(page: Page, served_app: ServedApp) -> None:
    page.goto("/#/compare")
    form = page.get_by_test_id("run-and-compare")
    fs = served_app.setup_id("Formula Student car")
    gt = served_app.setup_id("RWD GT car")
    expect(form.locator(f'input[data-setup-id="{gt}"]')).to_be_visible()
    for box in form.locator("input[type=checkbox]").all():
        box.set_checked(int(box.get_attribute("data-setup-id") or 0) in (fs, gt))
    page.locator("#rc-count").fill(SMALL_GRID)
    job_ids = run_and_compare(page, served_app, 120_000)

    traces = plot_data(page, "compare-ymd")
    line_colours = {
        t["color"] for t in traces if t["mode"] == "lines+markers" and "trim" not in t["name"]
    }
    assert len(line_colours) == 2, "each result is drawn in its own colour"

    compare = served_app.get(f"/api/compare?jobs={job_ids}")
    deltas = page.get_by_test_id("metric-deltas")
    row = deltas.locator("tr", has=page.get_by_role("rowheader", name="Max trimmed ay", exact=True))
    expect(row).to_have_count(1)
    cells = row.locator("td").all_text_contents()
    delta_g = compare["metrics"]["max_trim_ay_mps2"]["deltas"][1] / GRAVITY_MPS2
    # Values and delta shown in g to 4 significant digits.
    assert float(cells[2]) == pytest.approx(delta_g, rel=1e-3)

    diff = page.get_by_test_id("param-diff")
    mass_row = diff.locator(
        "tr", has=page.get_by_role("rowheader", name="mass.total_kg", exact=True)
    )
    expect(mass_row.locator("td.diff")).to_have_text("1300 kg")
    expect(mass_row.locator("td").first).to_have_text("290 kg")
    screenshot(page, "04-compare-ymd")

    # The same comparison from the result history: tick the two results, "Compare selected".
    page.goto("/#/results")
    for job_id in job_ids.split(","):
        page.get_by_label(f"select job {job_id} for comparison").check()
    page.get_by_test_id("compare-selected").click()
    page.wait_for_url(f"**/#/compare?jobs={job_ids}")
    expect(page.get_by_test_id("metric-deltas")).to_be_visible()

    # And their g-g envelopes.
    page.goto("/#/compare")
    expect(form.locator(f'input[data-setup-id="{gt}"]')).to_be_visible()
    for box in form.locator("input[type=checkbox]").all():
        box.set_checked(int(box.get_attribute("data-setup-id") or 0) in (fs, gt))
    page.locator("#rc-kind").select_option("gg")
    page.locator("#rc-speed").fill("100")
    gg_ids = run_and_compare(page, served_app, 180_000)
    traces = plot_data(page, "compare-gg")
    assert len({t["color"] for t in traces}) == 2
    assert len(traces) == 2  # one speed per setup
    # Issue 15: the last setup drawn covered the others; now transparent, one legend group each.
    styles = page.locator('[data-testid="compare-gg"]').evaluate(
        "gd => gd.data.map(t => [t.opacity, t.legendgroup, t.legendgrouptitle.text])"
    )
    assert all(opacity < 1 for opacity, _, _ in styles)
    assert len({group for _, group, _ in styles}) == 2
    assert all(group == title for _, group, title in styles)
    expect(page.locator("ul.legend")).to_contain_text("RWD GT car")
    compare = served_app.get(f"/api/compare?jobs={gg_ids}")
    row = page.get_by_test_id("metric-deltas").locator(
        "tr", has=page.get_by_role("rowheader", name="Lateral limit at 100 km/h", exact=True)
    )
    delta_g = compare["metrics"]["lateral_limit_100kph_mps2"]["deltas"][1] / GRAVITY_MPS2
    assert float(row.locator("td").nth(2).text_content() or "nan") == pytest.approx(
        delta_g, rel=1e-3
    )  # shown to 4 significant digits
    # The difference of the two envelopes: along θ = 0 (pure cornering) the envelope's vertex
    # is the level ax = 0, so the radius difference is the lateral-limit delta, to rounding.
    difference = plot_data(page, "compare-gg-delta")
    assert len(difference) == 1
    at_zero = difference[0]["y"][difference[0]["x"].index(0)]
    assert at_zero == pytest.approx(delta_g, rel=1e-9)
    screenshot(page, "04-compare-gg")


def test_revision_with_tyre_upload_history_diff_and_archive(
    page: Page, served_app: ServedApp
) -> None:
    source = served_app.get(f"/api/setups/{served_app.setup_id('FWD touring car')}")
    created = served_app.post(
        "/api/setups",
        {"setup": {**source["latest"]["setup"], "name": "History car"}, "note": "baseline"},
    )
    setup_id = created["id"]
    page.goto(f"/#/edit/{setup_id}")
    page.locator("#field-suspension-rear-arb_roll_stiffness_Nm_per_deg").fill("420")
    tir = REPO / "examples" / "tyres" / "mfeval" / "MagicFormula62_Parameters.tir"
    page.locator("#field-tyres-rear-upload").set_input_files(str(tir))
    expect(page.locator("#status")).to_contain_text("Uploaded MagicFormula62_Parameters.tir")
    page.locator("#save-note").fill("stiffer rear bar, MF 6.2 rear tyre")
    page.locator("#save-setup").click()
    expect(page.get_by_test_id("revision-history")).to_contain_text("stiffer rear bar")

    tyres = served_app.get("/api/tyres")["data"]
    uploaded = next(t for t in tyres if t["filename"] == "MagicFormula62_Parameters.tir")
    latest = served_app.get(f"/api/setups/{setup_id}")["latest"]
    assert latest["revision"] == 2
    assert latest["setup"]["tyres"]["rear"]["tir_sha256"] == uploaded["sha256"]
    assert latest["setup"]["suspension"]["rear"]["arb_roll_stiffness_Nm_per_deg"] == 420.0

    page.get_by_role("button", name="Diff to r1").click()
    diff = page.get_by_test_id("diff-r2")
    arb = diff.locator(
        "tr",
        has=page.get_by_role("rowheader", name="suspension.rear.arb_roll_stiffness_Nm_per_deg"),
    )
    expect(arb.locator("td")).to_have_text(["350 N·m/deg", "420 N·m/deg"])
    expect(arb.locator("td.diff")).to_have_text("420 N·m/deg")
    # Only what changed: the bar and the rear tyre reference, named by its file.
    expect(diff.locator("tbody tr")).to_have_count(2)
    expect(diff.locator("td.diff").nth(1)).to_have_text(
        f"MagicFormula62_Parameters.tir ({uploaded['sha256'][:8]})"
    )
    screenshot(page, "05-revision-history-diff")

    # Issue 15: "Edit from here" on r1 was titled "(new revision on r2)".
    first = page.get_by_test_id("revision-history").locator(".revision", has_text="baseline")
    first.get_by_role("link", name="Edit from here").click()
    expect(page.get_by_test_id("editor-title")).to_have_text(
        "Edit History car from r1 (saves r3, after r2)"
    )
    page.goto(f"/#/setups/{setup_id}")

    page.get_by_role("button", name="Archive").click()
    expect(page.get_by_role("button", name="Restore")).to_be_visible()
    page.goto("/#/setups")
    table = page.get_by_test_id("setup-table")
    expect(table.get_by_role("link", name="History car", exact=True)).to_have_count(0)
    page.get_by_label("show archived").check()
    expect(table.locator("tr.archived", has_text="History car")).to_have_count(1)


def test_run_panel_cancels_a_job(page: Page, served_app: ServedApp, console: ConsoleLog) -> None:
    console.expected.append("status of 422")
    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    # A bad parameter is refused with the field and its bound.
    page.locator("#ymd-beta-count").fill("0")
    page.locator("#run-start").click()
    expect(page.locator("#run-errors")).to_contain_text("params.beta_deg.count")
    expect(page.locator("#run-errors")).to_contain_text("within [1, 401]")
    # The largest grid the service accepts (141² < 20 000 points): seconds of work, so the
    # cancel lands while the job is queued or running.
    page.locator("#ymd-beta-count").fill("141")
    page.locator("#ymd-steer-count").fill("141")
    page.locator("#run-start").click()
    row = page.locator(".job-row").first
    row.get_by_role("button", name="Cancel").click()
    expect(row.get_by_test_id("job-status")).to_contain_text("cancelled", timeout=60_000)
    expect(row.get_by_test_id("open-result")).to_have_count(0)
    job_id = int(row.get_attribute("data-job-id") or 0)
    assert served_app.get(f"/api/jobs/{job_id}")["status"] == "cancelled"


def test_gg_viewer_with_measured_overlay(
    page: Page, served_app: ServedApp, console: ConsoleLog, tmp_path: Path
) -> None:
    # The service's 422 for the unreadable log below is logged by the browser as a resource.
    console.expected.append("status of 422")
    from cornerlab.telemetry import envelope_usage, read_telemetry

    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("gg")
    page.locator("#gg-speeds").fill("80, 140")
    page.locator("#gg-levels").fill("3")
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=180_000)
    page.get_by_test_id("open-result").first.click()

    traces = plot_data(page, "gg-plot")
    speed_lines = [t for t in traces if t["name"].endswith("km/h")]
    assert [t["name"].split()[-2] for t in speed_lines] == ["80", "140"]
    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    for trace, envelope in zip(speed_lines, result["envelopes"], strict=True):
        expected = [None if a is None else a / GRAVITY_MPS2 for a in envelope["ay_mps2"]]
        # The loop is closed by repeating the first point.
        assert trace["x"][:-1] == pytest.approx(expected, rel=ROUNDING)
        assert trace["x"][-1] == trace["x"][0]
    # Issue 15: the plot spanned -4..4 g for about +-1.3 g of data (equal scales widened ay).
    span = page.locator('[data-testid="gg-plot"]').evaluate(
        "gd => ({x: gd._fullLayout.xaxis.range, y: gd._fullLayout.yaxis.range})"
    )
    ay_values = [
        a / GRAVITY_MPS2 for e in result["envelopes"] for a in e["ay_mps2"] if a is not None
    ]
    ax_values = [
        a / GRAVITY_MPS2 for e in result["envelopes"] for a in e["ax_mps2"] if a is not None
    ]
    data_x = max(*ay_values, 0.0) - min(*ay_values, 0.0)
    data_y = max(*ax_values, 0.0) - min(*ax_values, 0.0)
    # The axes cover the data with at most a 6 % margin each side (plus plotly's rounding).
    assert span["x"][1] - span["x"][0] <= 1.2 * data_x
    assert span["y"][1] - span["y"][0] <= 1.2 * data_y
    limits = {t["name"].split("limit: ")[1] for t in traces if "limit: " in t["name"]}
    assert limits == {v for e in result["envelopes"] for v in e["limit"] if v is not None}
    surface = [t for t in plot_data(page, "ggv-plot") if t["type"] == "surface"]
    assert len(surface) == 1

    log = REPO / "examples" / "telemetry" / "synthetic-gt-lap.csv"
    # Issue 10: the page asks the service for the usage instead of parsing the CSV itself.
    with page.expect_request("**/api/telemetry/usage") as usage_request:
        page.locator("#measured-csv").set_input_files(str(log))
    assert usage_request.value.method == "POST"
    assert usage_request.value.post_data_json["job_id"] == job_id
    usage_text = page.get_by_test_id("usage")
    expect(usage_text).to_contain_text("Driver usage of the envelope over 221 samples")
    traces = plot_data(page, "gg-plot")
    measured = next(t for t in traces if t["name"] == "measured")
    # The page's usage per sample is the service-side definition (cornerlab.telemetry) to
    # rounding: same ray/edge intersection and linear interpolation in speed.
    reference = envelope_usage(result["envelopes"], read_telemetry(log)).usage
    shown = [row[1] / 100 for row in measured["customdata"]]
    assert shown == pytest.approx(list(reference), rel=1e-9)
    median = sorted(reference)[len(reference) // 2]
    expect(usage_text).to_contain_text(f"median {100 * median:.3g} %")
    screenshot(page, "06-gg-viewer-measured")

    # A log the service cannot read: its 422 names the column, shown beside the upload.
    bad = tmp_path / "no-speed.csv"
    bad.write_text("time_s,ax_g,ay_g\n0,0.1,0.9\n1,0.2,0.8\n", encoding="utf-8")
    page.locator("#measured-csv").set_input_files(str(bad))
    expect(page.get_by_test_id("measured-error")).to_contain_text(
        "no speed column in the header (time_s, ax_g, ay_g)"
    )


def test_weight_transfer_view(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("FWD touring car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("wt")
    page.locator("#wt-speed").fill("120")
    page.locator("#wt-ay").fill("0.8")
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()

    bars = plot_data(page, "wt-bars")
    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    # ay entered in g reaches the service in m/s².
    assert result["params"]["ay_mps2"] == pytest.approx(0.8 * GRAVITY_MPS2, rel=ROUNDING)
    assert [t["name"] for t in bars] == ["unsprung", "geometric", "elastic"]
    for trace in bars:
        key = f"{trace['name']}_N"
        expected = [
            result[m][axle][key] for axle in ("front", "rear") for m in ("linear", "solver")
        ]
        assert trace["y"] == pytest.approx(expected, rel=ROUNDING)
    table = page.get_by_test_id("wt-table")
    lltd = table.locator("tr", has=page.get_by_text("LLTD (front share)")).locator("td")
    assert float(lltd.nth(1).text_content() or "nan") == pytest.approx(
        result["linear"]["lltd_front"], rel=1e-3
    )  # shown to 4 significant digits
    plan = plot_data(page, "wt-plan")
    solver = next(t for t in plan if t["name"] == "solver wheel loads")
    assert [row[1] for row in solver["customdata"]] == pytest.approx(
        result["solver"]["wheel_loads_N"], rel=ROUNDING
    )
    # Left turn: the right-hand wheels (FR, RR) carry more than the left ones.
    fl, fr, rl, rr = result["solver"]["wheel_loads_N"]
    assert fr > fl and rr > rl
    # Issue 15: a literal "null" was appended under the condition line of every page.
    condition_block = page.get_by_test_id("result-wt").evaluate(
        "node => [...node.childNodes].filter(n => n.nodeType === Node.TEXT_NODE)"
        ".map(n => n.textContent).join('')"
    )
    assert condition_block == ""
    assert "null" not in (page.locator("main").text_content() or "")
    screenshot(page, "07-weight-transfer")

    # Beyond the car's grip the solver has no equilibrium: only the linear values are shown.
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("wt")
    page.locator("#wt-ay").fill("2.5")
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()
    expect(page.get_by_test_id("wt-no-solver")).to_be_visible()
    bars = plot_data(page, "wt-bars")
    assert bars[0]["x"] == ["front (linear)", "rear (linear)"]


def test_parameter_sweep(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("sweep")
    # Rear spring rate in N/mm on screen, N/m in the job.
    page.locator("#sweep-parameter").select_option("suspension.rear.spring_rate_N_per_m")
    page.locator("#sweep-values").fill("140, 220")
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()

    traces = plot_data(page, "sweep-plot")
    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    assert result["values"] == pytest.approx([140_000.0, 220_000.0], rel=ROUNDING)
    assert traces[0]["x"] == pytest.approx([140.0, 220.0], rel=ROUNDING)
    expected = [v / GRAVITY_MPS2 for v in result["metrics"]["max_trim_ay_mps2"]]
    assert traces[0]["y"] == pytest.approx(expected, rel=ROUNDING)
    expect(page.get_by_test_id("sweep-table")).to_contain_text("220 N/mm")
    screenshot(page, "08-parameter-sweep")


def test_ymd_over_rack_travel(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("RWD GT car (tabled)")
    page.goto(f"/#/setups/{setup_id}")
    steer_rows = page.locator(".range", has=page.locator("#ymd-steer-start"))
    rack_rows = page.locator(".range", has=page.locator("#ymd-rack-start"))
    expect(steer_rows).to_be_visible()
    expect(rack_rows).to_be_hidden()
    page.locator("#ymd-steer-axis").select_option("rack")
    # Issue 15: `.run-panel .range {display: flex}` overrode `hidden`, showing both rows.
    expect(steer_rows).to_be_hidden()
    expect(rack_rows).to_be_visible()
    page.locator("#ymd-beta-count").fill("5")
    page.locator("#ymd-rack-start").fill("-20")
    page.locator("#ymd-rack-stop").fill("20")
    page.locator("#ymd-rack-count").fill("5")
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()
    traces = plot_data(page, "ymd-plot")
    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    assert result["grid"]["rack_mm"] == pytest.approx([-20.0, -10.0, 0.0, 10.0, 20.0], rel=ROUNDING)
    rack_lines = [t["name"] for t in traces if " rack " in t["name"]]
    assert len(rack_lines) == 5
    assert "rack -20 mm" in rack_lines[0]


def test_handling_summary(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("RWD GT car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#run-kind").select_option("handling")
    page.locator("#handling-radii").fill("40")
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()
    traces = plot_data(page, "circular-plot")
    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    circle = result["circular"][0]
    assert [t["name"] for t in traces] == ["R = 40 m", "R = 40 m Ackermann L/R"]
    assert traces[0]["y"] == pytest.approx(circle["steer_deg"], rel=ROUNDING)
    # The Ackermann line is the kinematic steer L/R at this radius, flat against ay.
    assert traces[1]["y"] == [circle["ackermann_steer_deg"]] * 2
    expect(page.get_by_test_id("handling-metrics")).to_contain_text("Characteristic speed")
    gain = plot_data(page, "gain-plot")
    assert gain[0]["y"] == pytest.approx(result["yaw_rate_gain"]["gain_per_s"], rel=ROUNDING)


def test_token_protected_service(
    browser: Browser, tmp_path_factory: pytest.TempPathFactory
) -> None:
    workdir = tmp_path_factory.mktemp("auth")
    token = create_token(workdir, "jo")
    with serve(workdir) as app:
        context = browser.new_context(viewport={"width": 1280, "height": 900}, base_url=app.url)
        page = context.new_page()
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        source = app.setup_id("RWD GT car")

        page.goto(f"/#/edit/{source}")
        page.locator("#save-note").fill("without a token")
        page.locator("#save-setup").click()
        expect(page.locator("#status")).to_contain_text("set your API token")
        assert app.get(f"/api/setups/{source}")["revision"] == 1

        page.get_by_role("link", name="Token").click()
        expect(page.get_by_test_id("auth-state")).to_contain_text("This service has API tokens")
        page.locator("#api-token").fill(token)
        page.locator("#save-token").click()
        page.goto(f"/#/edit/{source}")
        # A revision equal to its parent stores nothing new (issue 10): change a value.
        page.locator("#field-suspension-rear-arb_roll_stiffness_Nm_per_deg").fill("420")
        page.locator("#save-note").fill("with jo's token")
        page.locator("#save-setup").click()
        expect(page.get_by_test_id("revision-history")).to_contain_text("with jo's token")
        latest = app.get(f"/api/setups/{source}")["latest"]
        # Once tokens exist the author is the token's name, whatever the form says.
        assert latest["revision"] == 2 and latest["author"] == "jo"

        # Issue 15: jobs the dashboard submitted with a token were recorded as "anonymous".
        page.locator("#ymd-beta-count").fill("3")
        page.locator("#ymd-steer-count").fill("3")
        page.locator("#run-start").click()
        expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
        job_id = int(page.locator(".job-row").first.get_attribute("data-job-id") or 0)
        assert app.get(f"/api/jobs/{job_id}")["author"] == "jo"
        row = page.get_by_test_id("jobs-table").locator(f'tr[data-job-id="{job_id}"]')
        expect(row).to_contain_text("jo")
        context.close()
    # The refused save is the one failed request the browser logs.
    assert [e for e in errors if "status of 401" not in e] == []


def test_ymd_viewer_says_why_points_have_no_equilibrium(page: Page, served_app: ServedApp) -> None:
    # 0.9 g of braking at constant heading: past the FWD car's combined-slip limit most of the
    # grid has no steady state; the viewer counts the reasons instead of drawing those points.
    setup_id = served_app.setup_id("FWD touring car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#ymd-beta-count").fill("5")
    page.locator("#ymd-long-mode").select_option("accel")
    page.locator("#ymd-long").fill("-0.9")
    page.locator("#run-start").click()
    expect(page.get_by_test_id("job-status").first).to_contain_text("done", timeout=120_000)
    page.get_by_test_id("open-result").first.click()
    plot_data(page, "ymd-plot")
    notes = page.get_by_test_id("ymd-point-notes")
    expect(notes).to_contain_text("wheel spin")
    job_id = int(page.url.rsplit("/", 1)[1])
    result = served_app.get(f"/api/jobs/{job_id}/result")
    statuses = [s for row in result["points"]["status"] for s in row]
    assert "wheel_spin" in statuses
    # Every point the page counts as failed carries NaN state in the result, never numbers.
    for row_c, row_n in zip(
        result["points"]["converged"], result["points"]["yaw_moment_Nm"], strict=True
    ):
        for ok, n in zip(row_c, row_n, strict=True):
            assert ok == (n is not None)
