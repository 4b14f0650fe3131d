"""The dataset cache: keyed by the content of what processing reads and by the pre-filter, a cache that cannot be
read rebuilt once with a warning, and a rebuild on request."""

from pathlib import Path

import pytest

from swift_pyg.config import dataset_from_config, load_config
from swift_pyg.data import NGSIM, write_ngsim_raw

from ..conftest import convoy_columns


@pytest.fixture
def root(tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    write_ngsim_raw(raw / "trajectories-0.txt", convoy_columns(n_vehicles=20, frames=120))
    return tmp_path


@pytest.mark.reliability("stale caches", "handled")
def test_an_edit_that_keeps_the_size_is_another_cache(root):
    first = NGSIM(str(root), "train", log=False)
    path = root / "raw" / "trajectories-0.txt"
    text = path.read_text()
    i = text.index("1 ")  # one digit changed: the same size, other trajectories
    path.write_text(text[:i] + "2" + text[i + 1 :])
    assert len(path.read_text()) == len(text)
    assert NGSIM(str(root), "train", log=False).processed_dir != first.processed_dir


@pytest.mark.reliability("stale caches", "handled")
def test_the_pre_filter_keys_the_cache(root):
    def crowded(data):
        return data.num_nodes > 1

    everything = NGSIM(str(root), "train", log=False)
    assert NGSIM(str(root), "train", pre_filter=crowded, log=False).processed_dir != everything.processed_dir


@pytest.mark.reliability("stale caches", "handled")
@pytest.mark.parametrize("damage", [b"truncated", b"", None])
def test_a_cache_that_cannot_be_read_is_rebuilt_once_with_a_warning(root, damage):
    first = NGSIM(str(root), "train", log=False)
    cache = Path(first.processed_dir)
    if damage is None:  # a truncated report
        (cache / "report.json").write_text('{"kept": ')
    else:
        (cache / "train.pt").write_bytes(damage)
    with pytest.warns(RuntimeWarning, match=f"the cache in {cache} cannot be read"):
        again = NGSIM(str(root), "train", log=False)
    assert len(again) == len(first) and again.report == first.report


@pytest.mark.reliability("stale caches", "handled")
def test_prepare_rebuild_builds_the_cache_again(root, capsys):
    from swift_pyg.cli import main

    flags = ["prepare", "ngsim", "--raw", str(root / "raw"), "--root", str(root / "data")]
    main(flags)
    config = load_config(None, ["data.source=ngsim", f"data.raw={root / 'raw'}", f"data.root={root / 'data'}"])
    built = Path(dataset_from_config(config, "train", log=False).processed_dir) / "train.pt"
    stamp = built.stat().st_mtime_ns
    main(flags)  # read, not built
    assert built.stat().st_mtime_ns == stamp
    main([*flags, "--rebuild"])
    assert built.stat().st_mtime_ns != stamp
