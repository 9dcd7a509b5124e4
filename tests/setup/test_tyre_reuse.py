"""Setups that share a tyre share its Magic Formula model (a sweep or study builds one vehicle
per setup), and nothing else leaks from one setup's tyre into another's."""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import pytest

from cornerlab.setup import convert as convert_module
from cornerlab.setup import parse_setup, to_vehicle
from cornerlab.tyre import MagicFormulaTyre
from cornerlab.tyre.tir import read_tir_text
from tests.setup.conftest import SETUPS, example_data, set_path

GT = example_data("rwd-gt-car")
TIR = SETUPS / "../tyres/mfeval/MagicFormula61_Parameters.tir"


def _vehicle(data: dict[str, Any], **kwargs: Any) -> Any:
    return to_vehicle(parse_setup(data, base_dir=SETUPS), base_dir=SETUPS, **kwargs)


def _count_models(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts MagicFormulaTyre constructions from a cold cache."""
    convert_module._mf_model.cache_clear()
    built = [0]
    original = MagicFormulaTyre.__init__

    def counting(self: MagicFormulaTyre, *args: Any, **kwargs: Any) -> None:
        built[0] += 1
        original(self, *args, **kwargs)

    monkeypatch.setattr(MagicFormulaTyre, "__init__", counting)
    return built


def test_setups_that_differ_elsewhere_share_one_tyre_model(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    built = _count_models(monkeypatch)
    soft = _vehicle(set_path(GT, "suspension.front.arb_roll_stiffness_Nm_per_deg", 500.0))
    stiff = _vehicle(set_path(GT, "suspension.front.arb_roll_stiffness_Nm_per_deg", 1300.0))
    # Both axles and both setups name one file with the same options: one model for all four.
    assert built[0] == 1
    assert soft.tyres.front is soft.tyres.rear is stiff.tyres.front
    assert soft.front.arb_roll_stiffness != stiff.front.arb_roll_stiffness


@pytest.mark.parametrize(
    ("path", "value"),
    [
        ("tyres.front.scaling", {"LMUY": 0.9}),
        ("tyres.front.inflation_pressure_Pa", 2.2e5),
        ("tyres.front.use_mode", 211),
    ],
)
def test_a_tyre_option_gets_its_own_model(
    monkeypatch: pytest.MonkeyPatch, path: str, value: Any
) -> None:
    built = _count_models(monkeypatch)
    base = _vehicle(GT)
    changed = _vehicle(set_path(GT, path, value))
    assert built[0] == 2
    assert changed.tyres.front is not base.tyres.front
    assert changed.tyres.rear is base.tyres.rear
    # The option reaches the forces: the same ones as a model built on its own from the file.
    key = path.rsplit(".", 1)[-1]
    alone = MagicFormulaTyre.from_file(
        TIR,
        scaling=value if key == "scaling" else None,
        use_mode=value if key == "use_mode" else 221,
    )
    if key == "inflation_pressure_Pa":
        alone.inflation_pressure = value
    inputs = (np.array([3000.0, 5000.0]), np.array([0.02, -0.05]), np.array([0.05, -0.1]), 0.01)
    got = changed.tyres.front.forces(*inputs)
    want = alone.forces(*inputs)
    assert np.array_equal(got.fy, want.fy) and np.array_equal(got.fx, want.fx)
    assert not np.array_equal(got.fy, base.tyres.front.forces(*inputs).fy)


def test_a_latin1_library_hash_stays_with_its_own_setup() -> None:
    # An old Latin-1 file in the service's library is keyed by its Latin-1 bytes' sha256; the
    # model built from that text carries the key, the cached model the text's own hash.
    text = read_tir_text(TIR) + "! pneu été\n"
    latin1 = hashlib.sha256(text.encode("latin-1")).hexdigest()
    utf8 = hashlib.sha256(text.encode("utf-8")).hexdigest()
    library = {latin1: text, utf8: text}
    data = GT
    for axle in ("front", "rear"):
        data = set_path(data, f"tyres.{axle}", {"model": "mf", "tir_sha256": latin1})
    first = _vehicle(data, tyre_text=library.__getitem__)
    again = _vehicle(data, tyre_text=library.__getitem__)
    assert first.tyre_hashes == again.tyre_hashes == (latin1,)
    assert first.tyres.front.sha256 == latin1
    by_utf8 = set_path(data, "tyres.front", {"model": "mf", "tir_sha256": utf8})
    other = _vehicle(by_utf8, tyre_text=library.__getitem__)
    assert other.tyres.front.sha256 == utf8 and other.tyres.rear.sha256 == latin1
