"""Field descriptions from attribute docstrings (`cornerlab.setup.docstrings`) are those
pydantic's own `use_attribute_docstrings` would give."""

from __future__ import annotations

import inspect

import pytest
from pydantic import BaseModel
from pydantic._internal._docs_extraction import extract_docstrings_from_cls

from cornerlab.setup import schema, table_schema
from cornerlab.setup.schema import FrontAxleSetup, Mass, Setup

MODELS = [
    value
    for module in (schema, table_schema)
    for value in vars(module).values()
    if isinstance(value, type)
    and issubclass(value, BaseModel)
    and value.__module__ == module.__name__
]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_descriptions_are_the_attribute_docstrings(model: type[BaseModel]) -> None:
    # Pydantic's own extraction on the class that declares each field (an inherited field
    # keeps its base's description).
    for name, info in model.model_fields.items():
        owner = next(c for c in model.__mro__ if name in inspect.get_annotations(c))
        expected = extract_docstrings_from_cls(owner, use_inspect=True).get(name)
        if expected is not None:
            assert info.description == expected, f"{model.__name__}.{name}"


def test_an_inherited_field_keeps_its_description_and_the_schema_carries_it() -> None:
    # motion_ratio is declared with its docstring on AxleSetup only.
    description = FrontAxleSetup.model_fields["motion_ratio"].description
    assert description is not None and description.startswith("Spring travel / wheel travel")
    properties = Setup.model_json_schema()["$defs"]["Mass"]["properties"]
    assert properties["cg_to_front_axle_m"]["description"] == (
        Mass.model_fields["cg_to_front_axle_m"].description
    )
    assert "CG to the front axle" in properties["cg_to_front_axle_m"]["description"]
