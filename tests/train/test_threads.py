import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

from swift_pyg.config import load_config
from swift_pyg.models import ConstantVelocity
from swift_pyg.train import evaluate
from swift_pyg.train.fit import CPUThreads
from swift_pyg.train.threads import RECHECK_S, busy_cores_elsewhere, cpu_threads, resolve_threads, usable_cores

from ..models.test_fixed_weights import fixed_batch


def test_a_whole_number_is_taken_as_it_is_and_anything_else_named():
    assert resolve_threads(3) == 3
    for bad in (0, -1, 1.5, "2", True):
        with pytest.raises(ValueError, match="trainer.threads"):
            resolve_threads(bad)


def test_auto_takes_the_free_cores_shared_by_the_training_processes(monkeypatch):
    monkeypatch.setattr("swift_pyg.train.threads.usable_cores", lambda: 4)
    for busy, processes, expected in ((0, 1, 4), (1, 1, 3), (3, 1, 1), (7, 1, 1), (0, 2, 2), (1, 2, 1)):
        monkeypatch.setattr("swift_pyg.train.threads.busy_cores_elsewhere", lambda b=busy: b)
        assert resolve_threads(None, processes) == expected


def test_omp_num_threads_caps_the_usable_cores(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert usable_cores() == 1
    monkeypatch.setenv("OMP_NUM_THREADS", "")
    assert usable_cores() >= 1


@pytest.mark.skipif(not Path("/proc/loadavg").is_file(), reason="the runnable-task count is Linux's")
def test_a_busy_process_beside_this_one_is_seen():
    busy_loop = "import time\nend = time.time() + 20\nwhile time.time() < end: pass"
    spin = subprocess.Popen([sys.executable, "-c", busy_loop])
    try:
        time.sleep(1.0)  # past its start-up
        assert busy_cores_elsewhere() >= 1
    finally:
        spin.kill()
        spin.wait()


def test_the_callback_sets_every_epoch_and_restores(monkeypatch):
    before = torch.get_num_threads()
    trainer = SimpleNamespace(world_size=1, num_nodes=1)
    fixed = CPUThreads(1)
    fixed.setup(trainer, None, "fit")
    assert torch.get_num_threads() == 1
    fixed.teardown(trainer, None, "fit")
    assert torch.get_num_threads() == before
    monkeypatch.setattr("swift_pyg.train.threads.usable_cores", lambda: 2)
    monkeypatch.setattr("swift_pyg.train.threads.busy_cores_elsewhere", lambda: 0)
    auto = CPUThreads(None)
    auto.setup(trainer, None, "fit")
    assert torch.get_num_threads() == 2
    monkeypatch.setattr("swift_pyg.train.threads.busy_cores_elsewhere", lambda: 1)  # a job started beside it
    auto.on_train_epoch_start(trainer, None)
    assert torch.get_num_threads() == 1
    # it ends mid-epoch: the cores come back at the first batch RECHECK_S after the last decision, not before
    monkeypatch.setattr("swift_pyg.train.threads.busy_cores_elsewhere", lambda: 0)
    auto.decided = time.monotonic() - RECHECK_S / 2
    auto.on_train_batch_start(trainer, None, None, 0)
    assert torch.get_num_threads() == 1
    auto.decided = time.monotonic() - RECHECK_S
    auto.on_train_batch_start(trainer, None, None, 1)
    assert torch.get_num_threads() == 2
    fixed.setup(trainer, None, "fit")  # a fixed count is never decided again
    fixed.on_train_batch_start(trainer, None, None, 2)
    assert torch.get_num_threads() == 1
    auto.teardown(trainer, None, "fit")
    assert torch.get_num_threads() == before


def test_evaluate_runs_with_the_threads_it_is_given():
    seen = []

    class Recording(ConstantVelocity):
        def forward(self, data, agents=None):
            seen.append(torch.get_num_threads())
            return super().forward(data, agents)

    before = torch.get_num_threads()
    evaluate(Recording(), fixed_batch().to_data_list(), threads=1)
    assert seen == [1] and torch.get_num_threads() == before
    with cpu_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before


def test_the_configuration_key_defaults_to_auto():
    assert load_config(None)["trainer"]["threads"] is None
    assert load_config(None, ["trainer.threads=1"])["trainer"]["threads"] == 1
