"""docs/adding-a-controller.md as a user follows it: its code blocks run in order, the
example controller registers, ``controllers.make`` builds it with parameters, and the
harness scores it beside ``pkm`` on the same tasks; ``register_controller`` refuses what
it cannot register."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pkm_gym.controllers import Controller, registry

DOC = Path(__file__).resolve().parents[1] / "docs" / "adding-a-controller.md"


@pytest.fixture
def own_registry(monkeypatch):
    """The registry as a copy, so that what a test registers goes with it."""
    monkeypatch.setattr(registry, "CONTROLLERS", dict(registry.CONTROLLERS))
    return registry.CONTROLLERS


def _code_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


@pytest.mark.slow
def test_the_pages_example_registers_runs_and_is_benched(own_registry, capsys) -> None:
    blocks = _code_blocks()
    assert len(blocks) == 3
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), namespace)
    assert own_registry["frozen-jacobian"] is namespace["FrozenJacobianController"]
    frozen = namespace["frozen"]
    assert frozen.gain == 0.8 and frozen.diagnostics["phase"] == "servo"
    assert frozen.jacobian_estimate.shape == (8, 3)  # four points, three joints
    records = namespace["records"]
    solved = {
        name: sum(r["success"] for r in records if r["controller"] == name)
        for name in ("pkm", "frozen-jacobian")
    }
    assert len(records) == 20
    # Near the goal a Jacobian explored once solves most tasks; tracking it solves more.
    assert 5 <= solved["frozen-jacobian"] <= solved["pkm"]
    assert "frozen-jacobian" in (namespace["folder"] / "summary.md").read_text()
    assert "frozen-jacobian" in capsys.readouterr().out


def test_register_controller_refuses_what_it_cannot_build_by_name(own_registry) -> None:
    with pytest.raises(ValueError, match="not a subclass"):
        registry.register_controller(dict)

    class Nameless(Controller):
        def _reset(self, m): ...

        def _act(self, m): ...

    with pytest.raises(ValueError, match="needs a class attribute name"):
        registry.register_controller(Nameless)
    for bad in ("pkm", "my[1]", "a:b", "two words"):
        named = type("Named", (Nameless,), {"name": bad})
        with pytest.raises(ValueError, match="is taken|may not hold"):
            registry.register_controller(named)
    good = type("Good", (Nameless,), {"name": "good-one"})
    assert registry.register_controller(good) is good
    assert registry.parameters("good-one") == []
