"""The job-kind registry: every kind complete, parameters typed with the command line's wording,
unknown names refused, normalised parameters stable, results matching their documented models."""

from __future__ import annotations

import pickle
import typing
from pathlib import Path
from typing import Any

import pytest

from cornerlab import kinds
from cornerlab.kinds import KindParams, ParamError, RunContext
from cornerlab.kinds.schemas import ResultBase
from cornerlab.results import to_jsonable

ROOT = Path(__file__).resolve().parents[2]
GT = ROOT / "examples" / "setups" / "rwd-gt-car.json"
GRID = {"start": -4.0, "stop": 4.0, "count": 3}
YMD = {"speed_kph": 100.0, "beta_deg": GRID, "steer_deg": GRID}


def _example(name: str) -> dict[str, Any]:
    schema = kinds.get(name).params.model_json_schema()
    example: dict[str, Any] = schema["examples"][0]
    return example


@pytest.mark.parametrize("name", kinds.KIND_MODULES)
def test_every_kind_is_complete(name: str) -> None:
    kind = kinds.get(name)
    assert kind.name == name and kind.description
    assert issubclass(kind.params, KindParams) and kind.params.kind == name
    assert issubclass(kind.result, ResultBase)
    # The result model names its kind, so the union of results is discriminated by it.
    assert typing.get_args(kind.result.model_fields["kind"].annotation) == (name,)
    assert kind.params.model_json_schema()["additionalProperties"] is False
    # Its example is valid, counts points, and its normalised form parses to itself.
    params = kind.parse(_example(name))
    assert kind.points(params) >= 1
    stored = params.normalised()
    assert kind.parse(stored).normalised() == stored


@pytest.mark.parametrize("name", kinds.KIND_MODULES)
def test_unknown_parameter_names_are_refused_naming_each(name: str) -> None:
    with pytest.raises(ParamError) as caught:
        kinds.parse(name, {**_example(name), "sped_kph": 100, "grid": 3})
    problems = caught.value.problems
    assert [p.loc for p in problems] == [("sped_kph",), ("grid",)]
    assert {p.type for p in problems} == {"extra_forbidden"}
    # The message lists what the kind does take.
    assert problems[0].message.startswith(f"is not a parameter of the {name} kind (it takes ")
    first = next(iter(kinds.get(name).params.model_fields))
    assert first in problems[0].message


@pytest.mark.parametrize(
    ("name", "params", "line"),
    [
        # The wording of the hand-written checks this registry replaced, message for message.
        ("ymd", {**YMD, "speed_kph": 900}, "speed_kph must be within [1, 500] (got 900)"),
        ("solve", {"speed_kph": 0.5, "beta_deg": 1, "steer_deg": 1}, "speed_kph must be within"),
        (
            "ymd",
            {**YMD, "beta_deg": {"start": -80, "stop": 8, "count": 17}},
            "beta_deg.start must be within [-45, 45] (got -80)",
        ),
        (
            "ymd",
            {**YMD, "beta_deg": {"start": -8, "stop": 8, "count": 1000}},
            "beta_deg.count must be an integer within [1, 401] (got 1000)",
        ),
        ("ymd", {**YMD, "throttle": 2}, "throttle must be within [-1, 1] (got 2)"),
        ("ymd", {**YMD, "speed_kph": "fast"}, "speed_kph must be a number (got 'fast')"),
        ("ymd", {**YMD, "speed_kph": True}, "speed_kph must be a number (got True)"),
        (
            "ymd",
            {**YMD, "throttle": 0.1, "tangential_accel_mps2": 1.0},
            "throttle and tangential_accel_mps2 are exclusive: give one",
        ),
        (
            "ymd",
            {**YMD, "rack_mm": GRID},
            "rack_mm and steer_deg are exclusive: give one",
        ),
        ("ymd", {"speed_kph": 100, "beta_deg": GRID}, "steer_deg is required"),
        (
            "ymd",
            {**YMD, "beta_deg": {"start": 1, "stop": 2, "count": 1}},
            "beta_deg.count must be >= 2 when start != stop",
        ),
        (
            "ymd",
            {**YMD, "beta_deg": {**GRID, "step": 1}},
            "beta_deg.step is not a range field (start, stop, count)",
        ),
        ("ymd", {**YMD, "method": "quick"}, "method must be 'fast' or 'reference' (got 'quick')"),
        ("gg", {"speed_kph": [60, 900]}, "speed_kph[1] must be within [1, 500] (got 900)"),
        ("gg", {"speed_kph": [60], "ax_levels": 50}, "ax_levels must be an integer within [1, 41]"),
        ("gg", {"speed_kph": [60], "ax_levels": 2.5}, "ax_levels must be an integer within"),
        (
            "gg",
            {"speed_kph": list(range(10, 140, 10))},
            "speed_kph must have 1 to 12 values (got 13)",
        ),
        ("gg", {}, "speed_kph is required"),
        ("wt", {"speed_kph": 100, "ay_mps2": 80}, "ay_mps2 must be within [-50, 50] (got 80)"),
        ("handling", {"radius_m": [1]}, "radius_m[0] must be within [5, 5000] (got 1)"),
        ("handling", {"radius_m": [40] * 7}, "radius_m must have 1 to 6 values (got 7)"),
        (
            "sweep",
            {**YMD, "parameter": "a..b", "values": [1.0]},
            "parameter must be the dotted path of a numeric setup field",
        ),
        (
            "sweep",
            {**YMD, "parameter": "mass.total_kg", "values": {"start": 1, "stop": 2, "count": 40}},
            "values.count must be an integer within [2, 25] (got 40)",
        ),
        (
            "sweep",
            {**YMD, "parameter": "mass.total_kg", "values": [1.0, float("nan")]},
            "values[1] must be a finite number (got nan)",
        ),
    ],
)
def test_messages_name_the_field_and_the_bound(
    name: str, params: dict[str, Any], line: str
) -> None:
    with pytest.raises(ParamError) as caught:
        kinds.parse(name, params)
    assert str(caught.value).startswith(line), str(caught.value)


def test_every_problem_is_reported_with_its_location() -> None:
    with pytest.raises(ParamError) as caught:
        kinds.parse("gg", {"speed_kph": [60, 900, 1000], "ax_levels": 50})
    error = caught.value
    assert [p.loc for p in error.problems] == [("speed_kph", 1), ("speed_kph", 2), ("ax_levels",)]
    assert error.field == "speed_kph[1]" and error.loc == ("speed_kph", 1)
    assert str(error).count("; ") == 2
    assert error.detail(("body", "params"))[0] == {
        "loc": ["body", "params", "speed_kph", 1],
        "msg": "speed_kph[1] must be within [1, 500] (got 900)",
        "type": "out_of_bounds",
    }
    # Workers send errors across processes.
    again = pickle.loads(pickle.dumps(error))
    assert str(again) == str(error) and again.problems == error.problems


def test_normalised_parameters_are_what_jobs_store() -> None:
    ymd = kinds.parse("ymd", {"speed_kph": 100, "beta_deg": 2, "steer_deg": GRID}).normalised()
    # The order and values written to a result's `params` (and a job's) since the first release.
    assert list(ymd) == [
        "speed_kph",
        "method",
        "throttle",
        "tangential_accel_mps2",
        "beta_deg",
        "steer_deg",
    ]
    assert ymd["speed_kph"] == 100.0 and isinstance(ymd["speed_kph"], float)
    assert ymd["beta_deg"] == {"start": 2.0, "stop": 2.0, "count": 1}
    assert (ymd["throttle"], ymd["tangential_accel_mps2"]) == (None, 0.0)
    rack = kinds.parse("ymd", {"speed_kph": 100, "beta_deg": GRID, "rack_mm": GRID}).normalised()
    assert "steer_deg" not in rack and rack["rack_mm"] == GRID
    sweep = kinds.parse(
        "sweep",
        {
            **YMD,
            "throttle": 0.0,
            "parameter": "mass.total_kg",
            "values": {"start": 1, "stop": 2, "count": 3},
        },
    ).normalised()
    assert list(sweep)[:2] == ["parameter", "values"] and sweep["values"] == [1.0, 1.5, 2.0]
    assert (sweep["throttle"], sweep["tangential_accel_mps2"]) == (0.0, None)
    handling = kinds.parse("handling", {"radius_m": None}).normalised()
    # A null parameter takes its default.
    assert handling["radius_m"] == [40.0, 100.0] and handling["gain_speed_kph"][0] == 20.0
    assert kinds.parse("gg", {"speed_kph": 60}).normalised() == {
        "speed_kph": [60.0],
        "ax_levels": 9,
    }


def test_json_schema_publishes_bounds_and_examples() -> None:
    ymd = kinds.get("ymd").params.model_json_schema()
    speed = ymd["properties"]["speed_kph"]
    assert (speed["minimum"], speed["maximum"]) == (1.0, 500.0) and "[km/h]" in speed["description"]
    axis = ymd["$defs"]["AngleRangeDeg"]["properties"]
    assert (axis["start"]["minimum"], axis["start"]["maximum"]) == (-45.0, 45.0)
    assert (axis["count"]["minimum"], axis["count"]["maximum"]) == (1, 401)
    gg = kinds.get("gg").params.model_json_schema()["properties"]
    assert (gg["speed_kph"]["minItems"], gg["speed_kph"]["maxItems"]) == (1, 12)
    assert (gg["ax_levels"]["minimum"], gg["ax_levels"]["maximum"]) == (1, 41)


def test_unknown_kind_and_a_sweep_without_its_setup() -> None:
    with pytest.raises(ParamError) as caught:
        kinds.get("stint")
    assert (
        caught.value.field == "kind"
        and "ymd, solve, gg, wt, handling, sweep, study, optimise, lap" in str(caught.value)
    )
    from cornerlab.setup import vehicle_from_file

    context = RunContext(vehicle=vehicle_from_file(GT))
    with pytest.raises(ParamError) as refused:
        kinds.run("sweep", context, {**YMD, "parameter": "mass.total_kg", "values": [1300.0]})
    assert refused.value.field == "kind" and "setup JSON" in str(refused.value)


SMALL = {
    "ymd": YMD,
    "solve": {"speed_kph": 100.0, "beta_deg": -1.0, "steer_deg": 1.0},
    "gg": {"speed_kph": [100.0], "ax_levels": 1},
    "wt": {"speed_kph": 100.0, "ay_mps2": 8.0},
    "handling": {"radius_m": [100.0], "gain_speed_kph": [50.0, 100.0]},
    "sweep": {**YMD, "parameter": "mass.total_kg", "values": [1250.0, 1350.0]},
    "study": {
        "parameters": [{"path": "mass.total_kg", "values": [1250.0, 1350.0]}],
        "analysis": {"kind": "ymd", "params": YMD},
        "outputs": ["max_trim_ay_mps2"],
        "tornado": False,
    },
    "optimise": {
        "parameters": [{"path": "mass.total_kg", "values": [1250.0, 1350.0]}],
        "analysis": {"kind": "ymd", "params": YMD},
        "objective": {"output": "max_ay_mps2"},
        "budget": 4,
    },
    "lap": {
        "track_csv": "distance_m,curvature_1pm\n0,0.025\n251.327,0.025\n",
        "speeds_kph": [60.0, 90.0],
        "ax_levels": 3,
    },
}


@pytest.fixture(scope="module")
def results() -> dict[str, dict[str, Any]]:
    import json

    from cornerlab.setup import load_setup, setup_sha256, to_vehicle

    setup, base_dir = load_setup(GT)
    context = RunContext(
        vehicle=to_vehicle(setup, base_dir=base_dir),
        setup=json.loads(GT.read_text()),
        base_dir=base_dir,
        setup_name=setup.name,
        setup_sha256=setup_sha256(setup),
    )
    return {name: to_jsonable(kinds.run(name, context, params)) for name, params in SMALL.items()}


@pytest.mark.parametrize("name", kinds.KIND_MODULES)
def test_results_are_what_their_models_document(
    results: dict[str, dict[str, Any]], name: str
) -> None:
    result = results[name]
    model = kinds.get(name).result
    # Every top-level key is documented and every documented key is written (a telemetry block
    # only with --telemetry), in the order of the provenance writer: kind, solver_version,
    # setup first, params last.
    documented = [k for k, f in model.model_fields.items() if f.is_required()]
    assert set(result) == set(documented)
    assert list(result)[:3] == ["kind", "solver_version", "setup"] and list(result)[-1] == "params"
    model.model_validate(result)
    assert result["setup"]["name"] == "RWD GT car" and len(result["setup"]["sha256"]) == 64
    assert kinds.parse(name, result["params"]).normalised() == result["params"]


def test_csv_of_every_kind(results: dict[str, dict[str, Any]]) -> None:
    rows = {name: kinds.result_to_csv(result).splitlines() for name, result in results.items()}
    assert len(rows["ymd"]) == 1 + 9  # a row per grid point
    assert rows["ymd"][0].startswith("beta_deg,steer_deg,ay_mps2,")
    assert len(rows["sweep"]) == 1 + 2 and rows["sweep"][0].startswith("mass.total_kg,")
    assert len(rows["solve"]) == len(rows["wt"]) == 2  # one row of dotted keys
    assert "linear.front.total_N" in rows["wt"][0].split(",")
    envelope = results["gg"]["envelopes"][0]
    assert len(rows["gg"]) == 1 + len(envelope["ay_mps2"])
    assert len(rows["handling"]) == 1 + len(results["handling"]["circular"][0]["ay_mps2"])
