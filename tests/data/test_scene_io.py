"""Scene files: a saved Data loads weights-only, a crafted one is refused before anything in it runs."""

import pytest
import torch

from swift_pyg.data import scene_to_data
from swift_pyg.data.scene import SceneError
from swift_pyg.data.scene_io import load_scene_data

from ..test_checkpoint import Payload
from .test_scene import make_scene


def test_a_saved_scene_loads_as_it_was(tmp_path):
    data = scene_to_data(make_scene(n=3))
    torch.save(data, tmp_path / "scene.pt")
    loaded = load_scene_data(tmp_path / "scene.pt")
    assert type(loaded) is type(data) and torch.equal(loaded.x, data.x) and loaded.scene_id == data.scene_id


@pytest.mark.reliability("code in a file", "clear error")
def test_a_crafted_or_foreign_scene_file_is_refused(tmp_path):
    marker = tmp_path / "ran"
    torch.save({"x": Payload(marker)}, tmp_path / "crafted.pt")
    with pytest.raises(SceneError, match="crafted.pt: not a scene this package loads"):
        load_scene_data(tmp_path / "crafted.pt")
    assert not marker.exists()
    torch.save({"x": torch.zeros(2)}, tmp_path / "dict.pt")
    with pytest.raises(SceneError, match="holds a dict, not a torch_geometric Data"):
        load_scene_data(tmp_path / "dict.pt")
