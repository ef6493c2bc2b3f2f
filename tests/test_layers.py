"""The import contract: layers, highest first; no module imports a layer above its own,
and the modules sharing a layer do not import each other. A module's layer is that of the
longest member naming it or a package above it. (The repository folders ``controllers/``
and ``benchmarks/`` are the packages ``pkm_gym.controllers`` and ``pkm_gym.benchmarks``;
their relative imports are resolved against the package.)"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {
    "pkm_gym": "pkm_gym",
    "controllers": "pkm_gym.controllers",
    "benchmarks": "pkm_gym.benchmarks",
}
LAYERS = (
    # The fuzz of the CLI's files drives the CLI: above it.
    ("pkm_gym.benchmarks.checks.fuzz.runner",),
    ("pkm_gym.benchmarks.checks.fuzz.files",),
    ("pkm_gym.benchmarks.checks.fuzz.records", "pkm_gym.benchmarks.checks.fuzz.images"),
    ("pkm_gym.benchmarks.checks.fuzz.cli",),
    # The browser check drives the viewer: above it.
    ("pkm_gym.cli", "pkm_gym.rl_zoo", "pkm_gym.benchmarks.checks.viewer_browser"),
    ("pkm_gym.viewer",),
    # What runs on the harness, by concern; none imports another.
    (
        "pkm_gym.benchmarks.checks",
        "pkm_gym.benchmarks.figures",
        "pkm_gym.benchmarks.learning",
        "pkm_gym.benchmarks.media",
        "pkm_gym.benchmarks.servo",
    ),
    ("pkm_gym.benchmarks.harness",),
    ("pkm_gym.benchmarks.analysis",),
    # The package's root and its records, the format every part above reads.
    ("pkm_gym.benchmarks",),
    # Trainers, their checkpoints' state, the controllers, the learned models' files.
    ("pkm_gym.controllers.learning",),
    ("pkm_gym.controllers.learning.state",),
    ("pkm_gym.controllers",),
    ("pkm_gym.controllers.models",),
    # The hardware boundary: protocols, limits, sources, dry-run and simulated arms.
    ("pkm_gym.hardware",),
    ("pkm_gym.envs", "pkm_gym.model_view"),
    ("pkm_gym.tasks.task_bank",),
    ("pkm_gym.tasks",),
    # The fast extra's kernels; its package's root holds no code.
    ("pkm_gym.compiled.view_prefilter", "pkm_gym.compiled.step", "pkm_gym.compiled"),
    ("pkm_gym.sensor",),
    ("pkm_gym.features", "pkm_gym.overlay", "pkm_gym.files.video", "pkm_gym.assets"),
    (
        "pkm_gym.mjcf_builder",
        "pkm_gym.rendering",
        "pkm_gym.camera",
        "pkm_gym.tasks.line_of_sight",
    ),
    # The line of sight's compiled loop: numpy and MuJoCo only.
    ("pkm_gym.compiled.line_of_sight",),
    ("pkm_gym.registry",),
    ("pkm_gym.robots",),
    (
        "pkm_gym.kinematics",
        "pkm_gym.files.atomic_files",
        "pkm_gym.measurement",
        "pkm_gym.files.nesting",
        "pkm_gym.image_jacobian",
        "pkm_gym.extras",
        "pkm_gym.files",
    ),
)
#: The package root may import only from this layer down (no env, no sensor).
ROOT_LAYERS_FROM = next(i for i, layer in enumerate(LAYERS) if "pkm_gym.features" in layer)


def _modules() -> dict[str, Path]:
    modules = {}
    for folder, package in FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            name = ".".join((package, *parts))
            if folder == "pkm_gym" and name.startswith(
                ("pkm_gym.controllers", "pkm_gym.benchmarks")
            ):
                continue
            modules[name] = path
    return modules


def _imports(path: Path, module: str) -> set[str]:
    """The pkm_gym modules (and names in them) that the file of ``module`` imports,
    relative imports resolved against its package."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            names.add(source)
            names.update(f"{source}.{alias.name}" for alias in node.names)
    return {name for name in names if name.startswith("pkm_gym")}


def _slot(module: str) -> tuple[int, str] | None:
    """The layer and member of ``module``: the longest member that is it or holds it."""
    slots = [
        (len(member), index, member)
        for index, layer in enumerate(LAYERS)
        for member in layer
        if module == member or module.startswith(member + ".")
    ]
    return max(slots)[1:] if slots else None


def test_every_module_has_a_layer() -> None:
    unplaced = [m for m in _modules() if m != "pkm_gym" and _slot(m) is None]
    assert not unplaced, f"put these modules in a layer of tests/test_layers.py: {unplaced}"


def test_nothing_imports_upward_or_sideways() -> None:
    broken = []
    for module, path in _modules().items():
        own = _slot(module)
        for target in _imports(path, module):
            other = _slot(target)
            if own is None or other is None:
                continue
            if other[0] < own[0] or (other[0] == own[0] and other[1] != own[1]):
                broken.append(f"{module} imports {target}")
    assert not broken, "\n".join(sorted(broken))


def test_package_root_imports_only_the_lowest_layers() -> None:
    imported = _imports(ROOT / "pkm_gym" / "__init__.py", "pkm_gym")
    assert all(_slot(name)[0] >= ROOT_LAYERS_FROM for name in imported), imported
