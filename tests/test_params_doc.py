"""``auv-track params`` documents every parameter of every registered component.

Checked against the dataclasses themselves (dataclasses.fields), so a field
added without a doc, or a component missing from the reference, fails here.
"""

from __future__ import annotations

import dataclasses

from auv_mujoco.base import registry
from auv_mujoco.cli.commands.params import markdown


def test_every_field_of_every_component_is_listed_with_a_reason():
    text = markdown()
    for kind in ("controllers", "triggers"):
        for name in registry.names(kind):
            cls = registry.load(kind, name).Params
            assert f'name = "{name}"' in text
            for f in dataclasses.fields(cls):
                assert f"| `{f.name}` |" in text, (name, f.name)
                assert f.metadata.get("doc"), f"{name}.{f.name} has no documented meaning/reason"
