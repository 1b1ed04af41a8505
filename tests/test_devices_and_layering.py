"""The accelerator setting resolves to a device with clear errors; the library's layers import downwards only."""

import ast
from pathlib import Path

import pytest
import torch

from epg.devices import resolve_device
from epg.train.settings import TrainSettings

ROOT = Path(__file__).resolve().parents[1]


def test_accelerator_resolves_and_rejects_what_it_cannot_honour():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="torch sees no CUDA GPU"):
            resolve_device("gpu")
    with pytest.raises(ValueError, match="accelerator must be one of"):
        TrainSettings(accelerator="tpu").validate()


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


@pytest.mark.parametrize("package, forbidden", [("policy", ("epg.train", "pipeline")),
                                                ("models", ("epg.train", "epg.policy", "pipeline")),
                                                ("evaluation", ("pipeline",)), ("sim", ("epg.train", "pipeline"))])
def test_lower_layers_do_not_import_higher_ones(package, forbidden):
    for f in sorted((ROOT / "epg" / package).glob("*.py")):
        bad = [m for m in _imports(f) if m.startswith(forbidden)]
        assert not bad, (f.name, bad)
