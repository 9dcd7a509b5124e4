"""A two-session debrief in the dashboard (issue 15), and the dashboard items of issues 10 and 16.

One setup with three revisions (FP1 baseline, FP2 stiffer front bar, FP2 softer rear spring) is
compared end to end: picked, overlaid, conditions checked, deltas read, Δ plots, setup sheets,
PNG and CSV exports. Each step writes a screenshot under test-output/screenshots/ (10-19-*).
"""

from __future__ import annotations

import copy
import re
from collections.abc import Iterator
from typing import Any

import pytest
from playwright.sync_api import Page, Route, expect

from tests.browser.conftest import ConsoleLog, ServedApp, screenshot
from tests.browser.test_dashboard import GRAVITY_MPS2, SMALL_GRID, plot_data

pytestmark = pytest.mark.browser

DEBRIEF = "Debrief GT"
SMALL_YMD = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 9},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 9},
}


@pytest.fixture(scope="module")
def debrief_setup(served_app: ServedApp) -> dict[str, Any]:
    """Three revisions of one GT setup, as two sessions would leave them."""
    gt = served_app.get(f"/api/setups/{served_app.setup_id('RWD GT car')}")["latest"]["setup"]
    body = copy.deepcopy(gt)
    body["name"] = DEBRIEF
    created = served_app.post(
        "/api/setups",
        {"setup": body, "note": "FP1 baseline", "car": "GT #7", "event": "Spa", "session": "FP1"},
    )
    setup_id = created["id"]
    stiffer = copy.deepcopy(body)
    stiffer["suspension"]["front"]["arb_roll_stiffness_Nm_per_deg"] = 1300.0
    served_app.post(
        f"/api/setups/{setup_id}/revisions", {"setup": stiffer, "note": "FP2 stiffer front bar"}
    )
    softer = copy.deepcopy(stiffer)
    softer["suspension"]["rear"]["spring_rate_N_per_m"] = 150_000.0
    served_app.post(
        f"/api/setups/{setup_id}/revisions", {"setup": softer, "note": "FP2 softer rear spring"}
    )
    return {"id": setup_id, "bodies": [body, stiffer, softer]}


def _download_text(page: Page, panel_testid: str, button: str) -> tuple[str, str]:
    panel = page.locator(".plot-panel", has=page.get_by_test_id(panel_testid))
    with page.expect_download() as info:
        panel.get_by_role("button", name=button).click()
    download = info.value
    path = download.path()
    if button == "Export PNG":
        with open(path, "rb") as handle:
            assert handle.read(8) == b"\x89PNG\r\n\x1a\n"
        return download.suggested_filename, ""
    with open(path, encoding="utf-8") as handle:
        return download.suggested_filename, handle.read()


def test_two_session_debrief_end_to_end(
    page: Page, served_app: ServedApp, debrief_setup: dict[str, Any]
) -> None:
    setup_id = debrief_setup["id"]
    page.goto("/#/compare")
    form = page.get_by_test_id("run-and-compare")
    expect(form.get_by_label(f"{DEBRIEF} r3", exact=True)).to_be_visible()
    for box in form.locator("input[data-revision]").all():
        box.set_checked(False)
    # The first ticked is the reference: r1, then r2, r3.
    for revision in (1, 2, 3):
        form.get_by_label(f"{DEBRIEF} r{revision}", exact=True).check()
    page.locator("#rc-count").fill(SMALL_GRID)
    screenshot(page, "10-debrief-pick-revisions")
    page.locator("#rc-start").click()
    # A function, not an expression: Playwright polls an expression with eval, which the page's
    # Content-Security-Policy (script-src 'self') refuses.
    page.wait_for_function("() => location.hash.includes('jobs=')", timeout=180_000)
    job_ids = [int(j) for j in page.url.split("jobs=")[1].split("&")[0].split(",")]
    assert len(job_ids) == 3
    jobs = [served_app.get(f"/api/jobs/{j}") for j in job_ids]
    assert [j["revision"] for j in jobs] == [1, 2, 3] and {j["setup_id"] for j in jobs} == {
        setup_id
    }

    # Conditions are checked before anything else is read.
    conditions = page.get_by_test_id("compare-conditions")
    expect(conditions.get_by_test_id("conditions-match")).to_contain_text("Conditions match")
    expect(conditions.get_by_test_id("conditions-match")).to_contain_text("100 km/h")
    expect(conditions.get_by_test_id("condition-warnings")).to_have_count(0)

    # Overlaid and distinguishable: one colour per revision, transparent lines, the reference
    # drawn last (on top) and wider, one legend group per setup with a few short entries.
    traces = page.locator('[data-testid="compare-ymd"][data-ready="true"]').evaluate(
        "gd => gd.data.map(t => ({name: t.name, mode: t.mode, color: t.line && t.line.color,"
        " opacity: t.opacity, group: t.legendgroup, title: t.legendgrouptitle && "
        "t.legendgrouptitle.text, showlegend: t.showlegend !== false, text: t.text,"
        " width: t.line && t.line.width, job: t.meta && t.meta.job}))"
    )
    lines = [t for t in traces if t["mode"] == "lines+markers" and "trim" not in t["name"]]
    assert len({t["color"] for t in lines}) == 3
    assert all(t["opacity"] is not None and t["opacity"] < 1 for t in lines)
    assert lines[-1]["job"] == job_ids[0] and lines[-1]["width"] > lines[0]["width"]
    groups = {t["group"] for t in traces if t["group"]}
    assert len(groups) == 3
    for group in groups:
        entries = [t for t in traces if t["group"] == group and t["showlegend"]]
        # Lines, trim line, max trimmed ay, limit (and any flag or unconverged markers).
        assert 1 <= len(entries) <= 6
        assert all(not t["name"].startswith(DEBRIEF) for t in entries)
        assert {t["title"] for t in entries} == {group}
    # No printed limit/trim values to overlap; the reference's lines are labelled at their ends.
    assert not [t for t in traces if t["mode"] == "markers+text"]
    labels = next(t for t in traces if t["mode"] == "text")
    assert "β 8°" in labels["text"] and "δ -8°" in labels["text"]
    screenshot(page, "11-debrief-overlay")

    # Per-setup toggle: hiding r2 hides its traces in every plot, and only them.
    r2 = page.get_by_label(f"show {DEBRIEF} r2 (#{job_ids[1]})", exact=True)
    r2.uncheck()
    visible = page.locator('[data-testid="compare-ymd"]').evaluate(
        "gd => gd.data.map(t => [t.meta && t.meta.job, t.visible])"
    )
    assert {v for job, v in visible if job == job_ids[1]} == {False}
    assert False not in {v for job, v in visible if job != job_ids[1]}
    delta_visible = page.locator('[data-testid="compare-ymd-delta"]').evaluate(
        "gd => gd.data.map(t => [t.meta.job, t.visible])"
    )
    assert {v for job, v in delta_visible if job == job_ids[1]} == {False}
    r2.check()

    # Zoom preset for the limit region: ay from 70 % of the smallest of the setups' largest
    # lateral reach to just past the largest (union of the per-setup regions).
    results = [served_app.get(f"/api/jobs/{j}/result") for j in job_ids]
    tops = [
        max(r["metrics"]["max_ay_mps2"], r["metrics"]["max_trim_ay_mps2"]) / GRAVITY_MPS2
        for r in results
    ]
    page.locator(".plot-panel", has=page.get_by_test_id("compare-ymd")).get_by_test_id(
        "zoom-limit"
    ).click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=compare-ymd]')._fullLayout.xaxis.range[0] > 0.5"
    )
    x_range = page.locator('[data-testid="compare-ymd"]').evaluate(
        "gd => gd._fullLayout.xaxis.range"
    )
    assert x_range == pytest.approx([0.7 * min(tops), 1.04 * max(tops)], rel=1e-9)
    screenshot(page, "12-debrief-limit-zoom")

    # Δ plot: ΔN at equal β and δ is N(r2) - N(r1) at every converged grid point.
    delta = plot_data(page, "compare-ymd-delta")
    first = next(t for t in delta if t["customdata"] and t["customdata"][0])
    reference, other = results[0], results[1]
    n0 = reference["points"]["yaw_moment_Nm"][0][0]
    n1 = other["points"]["yaw_moment_Nm"][0][0]
    assert first["y"][0] == pytest.approx(n1 - n0, rel=1e-12, abs=1e-9)
    assert first["x"][0] == pytest.approx(reference["points"]["ay_mps2"][0][0] / GRAVITY_MPS2)

    # Deltas: coloured by better/worse for grip, a % column, no float noise.
    deltas = page.get_by_test_id("metric-deltas")
    grip = deltas.locator('tr[data-metric="max_trim_ay_mps2"]')
    compare = served_app.get(f"/api/compare?jobs={','.join(map(str, job_ids))}")
    verdicts = compare["metrics"]["max_trim_ay_mps2"]["better"]
    cells = grip.locator("td")
    # Cells: 3 values, 2 deltas, 2 percentages, the unit.
    expect(cells).to_have_count(8)
    for k, verdict in ((1, verdicts[1]), (2, verdicts[2])):
        assert verdict in ("better", "worse", "same")
        expect(cells.nth(2 + k)).to_have_class(re.compile(verdict))
        delta_g = compare["metrics"]["max_trim_ay_mps2"]["deltas"][k] / GRAVITY_MPS2
        assert float(cells.nth(2 + k).text_content() or "nan") == pytest.approx(delta_g, rel=1e-3)
        assert (cells.nth(4 + k).text_content() or "").strip().split(" ")[1] == "%"
    for text in deltas.locator("td").all_text_contents():
        assert not re.search(r"\de-\d", text), f"float noise in the deltas: {text}"
    # A balance metric has no better direction: not coloured.
    balance = deltas.locator('tr[data-metric="limit_yaw_moment_Nm"] td').nth(3)
    expect(balance).to_have_class(re.compile("neutral"))
    screenshot(page, "13-debrief-deltas")

    # The reference is the user's: r2 chosen, deltas are against it.
    page.get_by_label(f"reference {DEBRIEF} r2 (#{job_ids[1]})", exact=True).check()
    page.wait_for_url(re.compile(f"reference={job_ids[1]}"))
    expect(deltas.locator("thead")).to_contain_text(f"{DEBRIEF} r2 (#{job_ids[1]}) (reference)")
    expect(page.get_by_test_id("metric-deltas").locator("th", has_text="Δ % ")).to_have_count(2)

    # Exports say what they are.
    name, _ = _download_text(page, "compare-ymd", "Export PNG")
    assert name == "ymd-compare.png"
    title = page.get_by_test_id("compare-ymd").get_attribute("data-export-title") or ""
    assert "YMD overlay" in title and f"{DEBRIEF} r1" in title and f"{DEBRIEF} r3" in title
    assert "100 km/h" in title and re.search(r"exported \d{4}-\d\d-\d\dT", title)
    name, csv_text = _download_text(page, "compare-ymd", "Export CSV")
    assert name == "ymd-compare.csv"
    lines = csv_text.strip().split("\n")
    meta = {
        line.split(":", 1)[0][2:]: line.split(":", 1)[1].strip() for line in lines if line[0] == "#"
    }
    assert set(meta) >= {"plot", "setup", "conditions", "solver version", "exported"}
    assert f"{DEBRIEF} r2 (#{job_ids[1]}) (reference)" in meta["setup"]
    assert meta["solver version"] == results[0]["solver_version"]
    header, *rows = [line for line in lines if line[0] != "#"]
    columns = header.split(",")
    # One naming style: the result JSON's SI-suffix names.
    assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", c) for c in columns), columns
    assert columns[:3] == ["trace", "ay_g", "yaw_moment_coefficient"] and "fz_N_FL" in columns
    assert len(rows) == len(set(rows)), "duplicated rows"
    grid_rows = [r for r in rows if "β =" in r]
    assert len(grid_rows) == 3 * 9 * 9
    screenshot(page, "14-debrief-exported")

    # Setup sheets, one per revision, printable one page each.
    page.get_by_test_id("open-sheets").click()
    sheets = page.locator(".sheet")
    expect(sheets).to_have_count(3)
    derived = page.get_by_test_id(f"sheet-{setup_id}-r2").get_by_test_id("sheet-derived")
    expect(derived).to_contain_text("Ride frequency front / rear")
    expect(derived).to_contain_text("LLTD, closed form (front share)")
    expect(derived).to_contain_text("Roll stiffness distribution (front)")
    expect(derived).to_contain_text("Cross weight (FL + RR)")
    sheet_data = served_app.get(f"/api/setups/{setup_id}/revisions/2/sheet")["derived"]
    lltd_row = derived.locator("tr", has_text="LLTD, closed form")
    expect(lltd_row).to_contain_text(f"{100 * sheet_data['lltd_front']:.4g} %")
    wheel_row = derived.locator("tr", has_text="Wheel rate front / rear")
    expect(wheel_row).to_contain_text(
        f"{sheet_data['front']['wheel_rate_N_per_m'] / 1000:.4g} N/mm"
    )
    expect(page.get_by_test_id(f"sheet-{setup_id}-r2")).to_contain_text("1300 N·m/deg")
    screenshot(page, "15-debrief-setup-sheets")
    page.emulate_media(media="print")
    assert page.locator("header").evaluate("n => getComputedStyle(n).display") == "none"
    assert sheets.first.evaluate("n => getComputedStyle(n).breakAfter") == "page"
    pdf = page.pdf(format="A4")
    pages = len(re.findall(rb"/Type\s*/Page(?![s\w])", pdf))
    assert pages == 3, f"{pages} printed pages for 3 setup sheets"
    page.emulate_media(media="screen")


def test_compare_warns_when_run_conditions_differ(
    page: Page, served_app: ServedApp, debrief_setup: dict[str, Any]
) -> None:
    setup_id = debrief_setup["id"]
    slow = served_app.post(
        "/api/jobs", {"setup_id": setup_id, "revision": 1, "kind": "ymd", "params": SMALL_YMD}
    )
    fast = served_app.post(
        "/api/jobs",
        {
            "setup_id": setup_id,
            "revision": 2,
            "kind": "ymd",
            "params": {**SMALL_YMD, "speed_kph": 200.0, "throttle": 0.1},
        },
    )
    for job in (slow, fast):
        assert served_app.wait_job(job["id"])["status"] == "done"
    page.goto(f"/#/compare?jobs={slow['id']},{fast['id']}")
    warnings = page.get_by_test_id("condition-warnings")
    expect(warnings).to_be_visible()
    expect(warnings.locator('li[data-condition="speed"]')).to_contain_text(
        f"100 km/h (job {slow['id']}), 200 km/h (job {fast['id']})"
    )
    expect(warnings.locator('li[data-condition="throttle mode"]')).to_contain_text("fixed throttle")
    # The deltas between different conditions say so.
    deltas = page.get_by_test_id("metric-deltas")
    expect(deltas.locator("thead")).to_contain_text("*")
    expect(deltas.locator('tr[data-metric="max_trim_ay_mps2"] td.not-comparable')).to_have_count(2)
    expect(page.get_by_text("ran under different conditions: these differences")).to_be_visible()
    screenshot(page, "16-compare-conditions-differ")


def test_decimal_comma_plausibility_warnings_and_display_units(
    page: Page, served_app: ServedApp, console: ConsoleLog
) -> None:
    console.expected.append("status of 422")
    source = served_app.setup_id("RWD GT car")
    page.goto(f"/#/edit/new?from={source}")
    page.locator("#field-name").fill("Comma car")
    bar = page.locator("#field-suspension-rear-arb_roll_stiffness_Nm_per_deg")
    # A decimal comma is a decimal point, not a tenfold value (issue 15: 1450,5 stored 14505).
    bar.fill("450,5")
    expect(
        page.locator("#field-suspension-rear-arb_roll_stiffness_Nm_per_deg-error")
    ).to_be_hidden()
    # An ambiguous number is refused in words, beside the field.
    spring = page.locator("#field-suspension-rear-spring_rate_N_per_m")
    spring.fill("1,450.5")
    spring_error = page.locator("#field-suspension-rear-spring_rate_N_per_m-error")
    expect(spring_error).to_contain_text("use one decimal separator")
    # The service's bound in the field's display unit: -50 N/mm, not -50000 N/m.
    spring.fill("-50")
    expect(spring_error).to_have_text("must be > 0 N/mm (got -50)")
    summary = page.locator("#editor-errors")
    expect(summary).to_contain_text("Rear suspension: Spring rate")
    spring.fill("180")
    expect(spring_error).to_be_hidden()
    # Plausibility: a value no circuit car has is said beside the field, and still saves.
    front_bar = page.locator("#field-suspension-front-arb_roll_stiffness_Nm_per_deg")
    front_bar.fill("14505")
    warning = page.locator("#field-suspension-front-arb_roll_stiffness_Nm_per_deg-warning")
    expect(warning).to_contain_text(
        "front anti-roll bar 14505 N·m/deg is more than any circuit car"
    )
    expect(page.get_by_test_id("editor-warnings")).to_contain_text("saving is still allowed")
    screenshot(page, "17-editor-decimal-comma-and-warnings")
    page.locator("#new-car").fill("GT #7")
    page.locator("#new-tags").fill("comma, typo")
    page.locator("#save-setup").click()
    expect(page.get_by_role("heading", level=2)).to_contain_text("Comma car")
    stored = served_app.get(f"/api/setups/{served_app.setup_id('Comma car')}")
    suspension = stored["latest"]["setup"]["suspension"]
    assert suspension["rear"]["arb_roll_stiffness_Nm_per_deg"] == 450.5
    assert suspension["front"]["arb_roll_stiffness_Nm_per_deg"] == 14505.0
    # The copy records where it came from, and its filing.
    assert (stored["source_setup_id"], stored["source_revision"]) == (source, 1)
    assert stored["car"] == "GT #7" and stored["tags"] == ["comma", "typo"]


def test_unsaved_changes_are_not_lost_without_a_prompt(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("FWD touring car")
    page.goto(f"/#/edit/{setup_id}")
    field = page.locator("#field-mass-total_kg")
    field.fill("1200")
    asked: list[str] = []

    def stay(dialog: Any) -> None:
        asked.append(dialog.message)
        dialog.dismiss()

    page.once("dialog", stay)
    page.get_by_role("link", name="Setups", exact=True).click()
    expect(page.get_by_test_id("setup-editor")).to_be_visible()
    assert asked and "unsaved changes" in asked[0]
    assert "#/edit/" in page.url
    expect(field).to_have_value("1200")
    page.once("dialog", lambda dialog: dialog.accept())
    page.get_by_role("link", name="Setups", exact=True).click()
    expect(page.get_by_test_id("setup-table")).to_be_visible()
    # Nothing was saved.
    assert served_app.get(f"/api/setups/{setup_id}")["revision"] == 1


def test_run_feedback_and_the_result_opens_when_done(page: Page, served_app: ServedApp) -> None:
    setup_id = served_app.setup_id("Formula Student car")
    page.goto(f"/#/setups/{setup_id}")
    page.locator("#ymd-beta-count").fill(SMALL_GRID)
    page.locator("#ymd-steer-count").fill(SMALL_GRID)
    page.locator("#run-start").click()
    row = page.locator(".job-row").first
    # Points done of the grid, moving until the end.
    expect(row.get_by_test_id("job-detail")).to_contain_text("of 81 points")
    expect(row.get_by_test_id("job-status")).to_contain_text("done", timeout=120_000)
    expect(row.get_by_test_id("job-detail")).to_contain_text("81 of 81 points")
    # The result opens under the run panel without leaving the page.
    opened = page.get_by_test_id("run-result")
    traces = plot_data(page, "ymd-plot")
    expect(opened.get_by_test_id("ymd-plot")).to_have_count(1)
    assert f"#/setups/{setup_id}" in page.url
    # Issue 15: points outside the tyre data's range were only a sentence; now on the plot.
    job_id = int(row.get_attribute("data-job-id") or 0)
    result = served_app.get(f"/api/jobs/{job_id}/result")
    flagged = sum(
        1
        for flags, oks in zip(
            result["points"]["tyre_warning"], result["points"]["converged"], strict=True
        )
        for flag, ok in zip(flags, oks, strict=True)
        if flag and ok
    )
    assert flagged > 0
    marked = [
        t for t in traces if t["name"].endswith(f"tyre data outside its valid range ({flagged})")
    ]
    assert len(marked) == 1 and len(marked[0]["x"]) == flagged
    expect(opened.get_by_test_id("ymd-point-notes")).to_contain_text(
        f"{flagged} with tyre data outside their valid range"
    )
    screenshot(page, "18-run-result-opened")


def test_csv_export_is_formula_injection_safe(page: Page, served_app: ServedApp) -> None:
    gt = served_app.get(f"/api/setups/{served_app.setup_id('RWD GT car')}")["latest"]["setup"]
    name = '=HYPERLINK("http://example.invalid","x") & <b>'
    created = served_app.post("/api/setups", {"setup": {**gt, "name": name}})
    job = served_app.post(
        "/api/jobs",
        {
            "setup_id": created["id"],
            "kind": "ymd",
            "params": {**SMALL_YMD, "beta_deg": {"start": -4, "stop": 4, "count": 3}},
        },
    )
    assert served_app.wait_job(job["id"])["status"] == "done"
    page.goto(f"/#/results/{job['id']}")
    plot_data(page, "ymd-plot")
    _, csv_text = _download_text(page, "ymd-plot", "Export CSV")
    lines = csv_text.strip().split("\n")
    # No cell a spreadsheet would run: the name starts with an apostrophe wherever it is.
    for line in lines:
        for cell in re.findall(r'(?:^|,)("(?:[^"]|"")*"|[^,]*)', line):
            text = cell.strip('"')
            assert not re.match(r"[=+@\t\r]", text), line
            assert not re.match(r"-[^\d.]", text), line
    assert any(line.startswith("\"'=HYPERLINK") for line in lines)
    # Plotly's escaping of the name stays out of the file: the text as the user typed it.
    assert "&#" not in csv_text and "<b>" in csv_text


def test_library_pages_with_one_request_per_page(
    page: Page, served_app: ServedApp, debrief_setup: dict[str, Any]
) -> None:
    gt = served_app.get(f"/api/setups/{served_app.setup_id('RWD GT car')}")["latest"]["setup"]
    # 51 more: past one page of 50 however many the other tests made (fewer than 100 in all,
    # the page size the tests' own look-ups read).
    for n in range(51):
        served_app.post(
            "/api/setups",
            {"setup": {**gt, "name": f"Paging car {n:02d}"}, "car": "Paging", "tags": ["bulk"]},
        )
    requests: list[str] = []
    page.on("request", lambda request: requests.append(request.url))
    page.goto("/#/setups")
    table = page.get_by_test_id("setup-table")
    expect(table.locator("tbody tr")).to_have_count(50)
    # Issue 16: one request per setup (885 for 884 setups); now one paged list.
    assert [u for u in requests if re.search(r"/api/setups/\d+", u)] == []
    assert len([u for u in requests if "/api/setups?" in u]) == 1
    pager = page.get_by_test_id("library-pager")
    total = served_app.get("/api/setups?limit=1")["total"]
    expect(pager).to_contain_text(f"1–50 of {total}")
    pager.get_by_role("button", name="Next").click()
    expect(pager).to_contain_text(f"51–{total} of {total}")
    expect(table.locator("tbody tr")).to_have_count(total - 50)
    # Filters and search run on the service.
    page.locator("#filter-q").fill(DEBRIEF)
    page.locator("#filter-q").press("Enter")
    expect(table.locator("tbody tr")).to_have_count(1)
    expect(table).to_contain_text("GT #7")
    page.goto("/#/setups?tag=bulk&car=Paging")
    expect(table.locator("tbody tr")).to_have_count(50)
    expect(pager).to_contain_text("1–50 of 51")
    screenshot(page, "19-library-filters")


@pytest.fixture
def many_jobs(page: Page, served_app: ServedApp) -> Iterator[list[dict[str, Any]]]:
    """The jobs list answered as a team history of 130 jobs would be (the real newest job,
    repeated under older ids), following the list contract: `limit`, `offset`, `total`."""
    job = served_app.post(
        "/api/jobs",
        {
            "setup_id": served_app.setup_id("FWD touring car"),
            "kind": "ymd",
            "params": {**SMALL_YMD, "beta_deg": {"start": -4, "stop": 4, "count": 3}},
        },
    )
    real = served_app.wait_job(job["id"])
    assert real["status"] == "done"
    history = [{**real, "id": real["id"] + 1000 - n} for n in range(130)]
    seen: list[tuple[int, int]] = []

    def answer(route: Route) -> None:
        query = dict(re.findall(r"[?&](\w+)=(\w+)", route.request.url))
        limit, offset = int(query.get("limit", 100)), int(query.get("offset", 0))
        seen.append((limit, offset))
        route.fulfill(json={"data": history[offset : offset + limit], "total": len(history)})

    page.route(re.compile(r"/api/jobs\?"), answer)
    yield history
    # More than one page was asked for: the history beyond the first page is reachable.
    assert len(seen) >= 2 and seen[1][1] == seen[0][0]


def test_results_history_beyond_one_page_is_reachable(
    page: Page, many_jobs: list[dict[str, Any]]
) -> None:
    count = len(many_jobs)
    page.goto("/#/results")
    pager = page.get_by_test_id("jobs-pager")
    expect(pager).to_contain_text(f"1–50 of {count}")
    for _ in range(2):
        pager.get_by_role("button", name="Older").click()
    expect(pager).to_contain_text(f"101–{count} of {count}")
    table = page.get_by_test_id("jobs-table")
    expect(table.locator("tbody tr")).to_have_count(count - 100)
    # The oldest job of the history is on the last page, with its key metrics as columns.
    oldest = table.locator(f'tr[data-job-id="{many_jobs[-1]["id"]}"]')
    expect(oldest).to_have_count(1)
    expect(table.locator("thead")).to_contain_text("Grip [g]")
    grip = many_jobs[-1]["result"]["metrics"]["max_trim_ay_mps2"]
    expect(oldest).to_contain_text(f"{grip / GRAVITY_MPS2:.4g}")
    # A filter searches the whole history, not one page.
    page.get_by_test_id("jobs-search").fill("no such setup")
    expect(pager).to_contain_text("0 of 0")


def test_weight_transfer_comparison_is_a_plot_with_labels(
    page: Page, served_app: ServedApp, debrief_setup: dict[str, Any]
) -> None:
    params = {"speed_kph": 120.0, "ay_mps2": 0.8 * GRAVITY_MPS2}
    jobs = [
        served_app.post(
            "/api/jobs",
            {"setup_id": debrief_setup["id"], "revision": r, "kind": "wt", "params": params},
        )
        for r in (1, 2)
    ]
    for job in jobs:
        assert served_app.wait_job(job["id"])["status"] == "done"
    page.goto(f"/#/compare?jobs={jobs[0]['id']},{jobs[1]['id']}")
    lltd = plot_data(page, "compare-wt-lltd")
    results = [served_app.get(f"/api/jobs/{job['id']}/result") for job in jobs]
    for trace, result in zip(lltd, results, strict=True):
        assert trace["y"] == pytest.approx(
            [100 * result["linear"]["lltd_front"], 100 * result["solver"]["lltd_front"]],
            rel=1e-12,
        )
    loads = plot_data(page, "compare-wt-loads")
    assert loads[1]["y"] == pytest.approx(results[1]["solver"]["wheel_loads_N"], rel=1e-12)
    # A stiffer front bar moves load transfer to the front: the linear LLTD grows.
    assert lltd[1]["y"][0] > lltd[0]["y"][0]
    # Labels, not raw keys ("Lltd front", "Solver roll").
    deltas = page.get_by_test_id("metric-deltas")
    expect(deltas).to_contain_text("LLTD (front share), linear")
    expect(deltas).to_contain_text("Roll angle, solver")
    expect(deltas).not_to_contain_text("Lltd front")


def test_any_two_revisions_diff_revert_and_filing(
    page: Page, served_app: ServedApp, debrief_setup: dict[str, Any]
) -> None:
    setup_id = debrief_setup["id"]
    page.goto(f"/#/setups/{setup_id}")
    compare = page.get_by_test_id("revision-compare")
    # From r1 to r3 (not only a revision against its parent), with a Δ column.
    page.locator("#diff-from").select_option("1")
    page.locator("#diff-to").select_option("3")
    table = compare.get_by_test_id("diff-any")
    bar = table.locator(
        "tr",
        has=page.get_by_role("rowheader", name="suspension.front.arb_roll_stiffness_Nm_per_deg"),
    )
    expect(bar.locator("td")).to_have_text(
        ["900 N·m/deg", "1300 N·m/deg", "+400 N·m/deg", "Front suspension: Anti-roll bar"]
    )
    spring = table.locator(
        "tr", has=page.get_by_role("rowheader", name="suspension.rear.spring_rate_N_per_m")
    )
    expect(spring.locator("td").nth(2)).to_have_text("-30 N/mm")
    expect(table.locator("tbody tr")).to_have_count(2)
    # Filing: car, event, session and tags belong to the record, not to a revision.
    expect(page.locator("#record-car")).to_have_value("GT #7")
    page.locator("#record-session").fill("FP3")
    page.locator("#record-tags").fill("debrief, dry")
    page.locator("#record-save").click()
    expect(page.locator("#status")).to_contain_text("Filed Debrief GT: GT #7 · Spa · FP3")
    filed = served_app.get(f"/api/setups/{setup_id}")
    assert filed["session"] == "FP3" and filed["tags"] == ["debrief", "dry"]
    assert filed["revision"] == 3
    # Revert to r1: a new revision r4 with r1's body; the history stays.
    page.once("dialog", lambda dialog: dialog.accept())
    page.get_by_test_id("revert-r1").click()
    expect(page.get_by_test_id("revision-history")).to_contain_text("revert to r1")
    latest = served_app.get(f"/api/setups/{setup_id}")["latest"]
    assert latest["revision"] == 4 and latest["based_on_revision"] == 1
    assert latest["setup"] == debrief_setup["bodies"][0]
