"""nuScenes through the official devkit, on a minimal fixture of its JSON tables (no download)."""

import json

import numpy as np
import pytest

pytest.importorskip("nuscenes", reason="the nuScenes devkit is not installed (pip install 'swift_pyg[nuscenes]')")

from swift_pyg.data import NuScenes  # noqa: E402

SCENES = {"scene-0061": "log0", "scene-0103": "log1"}  # one mini_train and one mini_val scene
AGENTS = [
    ("cara", "vehicle.car", (0.0, 0.0), (10.0, 0.0)),
    ("carb", "vehicle.car", (-20.0, 3.5), (12.0, 0.0)),
    ("truck", "vehicle.truck", (30.0, -3.5), (8.0, 0.5)),
    ("walker", "human.pedestrian.adult", (5, 8), (1, 0)),
    ("far", "vehicle.car", (400.0, 0.0), (10.0, 0.0)),
]


def write_fixture(root, samples=20, gap=("carb", 6)):
    """Two scenes of ``samples`` samples at 2 Hz; ``gap``: an agent not annotated at one sample."""
    tables = {
        name: []
        for name in (
            "attribute",
            "visibility",
            "sensor",
            "calibrated_sensor",
            "ego_pose",
            "sample_data",
            "instance",
            "sample",
            "sample_annotation",
            "scene",
            "log",
        )
    }
    tables["category"] = [
        {"token": f"cat_{name}", "name": name, "description": "", "index": i}
        for i, name in enumerate(sorted({a[1] for a in AGENTS}))
    ]
    prediction = {}
    for s, (scene_name, log) in enumerate(SCENES.items()):
        tables["log"].append(
            {"token": log, "location": "boston-seaport", "logfile": "", "vehicle": "", "date_captured": ""}
        )
        sample_tokens = [f"s{s}k{k}" for k in range(samples)]  # tokens without "_", like the real ones
        for k, token in enumerate(sample_tokens):
            tables["sample"].append(
                {
                    "token": token,
                    "timestamp": 1_000_000 * (100 + s * 100) + 500_000 * k,
                    "prev": sample_tokens[k - 1] if k else "",
                    "next": sample_tokens[k + 1] if k + 1 < samples else "",
                    "scene_token": f"sc{s}",
                }
            )
        tables["scene"].append(
            {
                "token": f"sc{s}",
                "name": scene_name,
                "log_token": log,
                "nbr_samples": samples,
                "first_sample_token": sample_tokens[0],
                "last_sample_token": sample_tokens[-1],
                "description": "",
            }
        )
        for name, category, start, velocity in AGENTS:
            inst = f"{name}{s}"
            steps = [k for k in range(samples) if (name, k) != gap]
            anns = [f"{inst}ann{k}" for k in steps]
            for i, k in enumerate(steps):
                x, y = np.add(start, np.multiply(velocity, 0.5 * k))
                tables["sample_annotation"].append(
                    {
                        "token": anns[i],
                        "sample_token": sample_tokens[k],
                        "instance_token": inst,
                        "translation": [float(x), float(y), 0.0],
                        "size": [1.9, 4.5, 1.6],
                        "rotation": [1, 0, 0, 0],
                        "prev": anns[i - 1] if i else "",
                        "next": anns[i + 1] if i + 1 < len(anns) else "",
                        "attribute_tokens": [],
                        "visibility_token": "",
                        "num_lidar_pts": 10,
                        "num_radar_pts": 0,
                    }
                )
            tables["instance"].append(
                {
                    "token": inst,
                    "category_token": f"cat_{category}",
                    "nbr_annotations": len(anns),
                    "first_annotation_token": anns[0],
                    "last_annotation_token": anns[-1],
                }
            )
        prediction[scene_name] = [f"cara{s}_{sample_tokens[k]}" for k in (4, 8)] + [f"truck{s}_{sample_tokens[5]}"]
    tables["map"] = [
        {
            "token": "map0",
            "filename": "maps/map0.png",
            "category": "semantic_prior",
            "log_tokens": list(SCENES.values()),
        }
    ]
    (root / "v1.0-mini").mkdir(parents=True)
    for name, rows in tables.items():
        (root / "v1.0-mini" / f"{name}.json").write_text(json.dumps(rows))
    (root / "maps" / "prediction").mkdir(parents=True)
    (root / "maps" / "map0.png").write_bytes(b"")
    (root / "maps" / "prediction" / "prediction_scenes.json").write_text(json.dumps(prediction))
    return prediction


def test_prediction_windows_become_scenes(tmp_path):
    write_fixture(tmp_path / "nuscenes")
    sets = {
        s: NuScenes(str(tmp_path / "ds"), s, raw_dir=str(tmp_path / "nuscenes"), version="v1.0-mini", log=False)
        for s in ("train", "val", "test")
    }
    assert [len(sets[s]) for s in ("train", "val", "test")] == [3, 3, 3]
    data = sets["train"][0]  # car a at sample 4 of scene-0061
    assert data.scene_id == "cara0_s0k4" and data.x.shape == (3, 5, 4) and data.y.shape == (3, 12, 2)
    assert data.num_nodes == 3  # car b and the truck; not the walker, not "far"
    assert data.x_mask[:, -1].all() and data.target_mask.tolist() == [True, False, False]
    # the target drives at 10 m/s along +x of its frame; its future is 5 m per 0.5 s step
    assert torch_close(data.x[0, -1, 2:], [10.0, 0.0]) and torch_close(data.y[0, :2, 0], [5.0, 10.0])
    # car b was not annotated at sample 6: the first future step is masked, the others are there
    b = int((data.x[:, -1, 1] > 1).nonzero()[0])
    assert data.y_mask[b].tolist() == [True] + [False] + [True] * 10
    report = sets["train"].report
    assert report["kept_windows"] == 9 and report["masked_future_steps"] > 0


def write_map(root, lanes_y=(0.0, 3.5, 40.0, 300.0)):
    """A map expansion with straight lanes along x (the devkit's layers, arcline paths of one segment)."""
    layers = {
        k: []
        for k in (
            "polygon",
            "line",
            "node",
            "drivable_area",
            "road_segment",
            "road_block",
            "lane",
            "ped_crossing",
            "walkway",
            "stop_line",
            "carpark_area",
            "road_divider",
            "lane_divider",
            "traffic_light",
            "lane_connector",
        )
    }
    arcs = {}
    for i, y in enumerate(lanes_y):
        corners = [(-100.0, y - 1.75), (300.0, y - 1.75), (300.0, y + 1.75), (-100.0, y + 1.75)]
        layers["node"] += [{"token": f"n{i}{k}", "x": x, "y": yy} for k, (x, yy) in enumerate(corners)]
        layers["polygon"].append(
            {"token": f"p{i}", "exterior_node_tokens": [f"n{i}{k}" for k in range(4)], "holes": []}
        )
        layers["lane"].append(
            {
                "token": f"lane{i}",
                "polygon_token": f"p{i}",
                "lane_type": "CAR",
                "from_edge_line_token": "",
                "to_edge_line_token": "",
                "left_lane_divider_segments": [],
                "right_lane_divider_segments": [],
            }
        )
        arcs[f"lane{i}"] = [
            {
                "start_pose": [-100.0, y, 0.0],
                "end_pose": [300.0, y, 0.0],
                "shape": "LSR",
                "radius": 999.999,
                "segment_length": [0.0, 400.0, 0.0],
            }
        ]
    (root / "maps" / "expansion").mkdir(parents=True)
    (root / "maps" / "expansion" / "boston-seaport.json").write_text(
        json.dumps(
            {"version": "1.3", "canvas_edge": [2000.0, 2000.0], **layers, "arcline_path_3": arcs, "connectivity": {}}
        )
    )


def test_lanes_from_the_map_expansion(tmp_path):
    write_fixture(tmp_path / "nuscenes")
    write_map(tmp_path / "nuscenes")
    data = NuScenes(str(tmp_path / "ds"), "train", raw_dir=str(tmp_path / "nuscenes"), version="v1.0-mini", log=False)[
        0
    ]
    # the lanes at y = 0, 3.5 and 40 m lie within 50 m of the target (at (20, 0)); the one at 300 m does not
    assert data.lane_pos.shape == (3, 20, 2) and data.lane_mask.all()
    assert (data.lane_pos.norm(dim=-1) <= 50.0 + 1e-4).all()  # cut to the neighbourhood
    assert torch_close(data.lane_pos[0, :, 1], [0.0] * 20)  # the target's lane, along its +x


def torch_close(tensor, values):
    return np.allclose(tensor.numpy(), values, atol=1e-5)


def test_prepare_from_the_command_line(tmp_path, capsys):
    from swift_pyg.cli import main

    write_fixture(tmp_path / "nuscenes")
    main(
        [
            "prepare",
            "nuscenes",
            "--raw",
            str(tmp_path / "nuscenes"),
            "--out",
            str(tmp_path / "ds"),
            "data.options.version=v1.0-mini",
        ]
    )
    out = capsys.readouterr().out
    assert "train: 3 windows" in out and '"kept_windows": 9' in out


def test_a_missing_dataroot_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="prediction_scenes.json"):
        NuScenes(str(tmp_path / "ds"), "train", raw_dir=str(tmp_path / "missing"), version="v1.0-mini", log=False)


def test_trains_from_a_configuration(tmp_path):
    """The shipped nuscenes configuration on the devkit fixture: the nuScenes protocol (2 Hz, 6 s, minADE_5 / minADE_1 /
    minFDE_1, L_ADE + L_NLL) and the map expansion's lanes through the registry, a short run."""
    from swift_pyg.checkpoint import load_model
    from swift_pyg.config import load_config
    from swift_pyg.train import train

    write_fixture(tmp_path / "nuscenes")
    write_map(tmp_path / "nuscenes")
    config = load_config(
        "nuscenes",
        [
            f"data.raw={tmp_path / 'nuscenes'}",
            f"data.root={tmp_path / 'ds'}",
            "data.options.version=v1.0-mini",
            "data.batch_size=2",
            "model.config.architecture.hidden=8",
            "model.config.architecture.heads=2",
            "model.config.architecture.modes=2",
            "trainer.max_epochs=1",
            "trainer.progress_bar=false",
        ],
    )
    summary = train(config, tmp_path / "run")
    assert summary["epochs"] == 1 and {"test_min_ade_5", "test_min_ade_1", "test_min_fde_1"} <= set(summary["test"])
    model, hparams = load_model(tmp_path / "run" / "checkpoints" / "last.ckpt")
    assert hparams["protocol"] == "nuscenes" and model.config.loss.protocol == "nuscenes"
    assert model.config.architecture.horizon == 12 and model.map_encoder is not None
    # the map path through evaluate, predict and plot (their loaders batch lane_pos with its own batch vector)
    from swift_pyg.cli import main

    checkpoint = str(tmp_path / "run" / "checkpoints" / "last.ckpt")
    main(["evaluate", "--checkpoint", checkpoint, "--out", str(tmp_path / "eval")])
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())["models"]["swift"]
    assert {"min_ade_5", "min_ade_1", "min_fde_1"} <= set(metrics) and not metrics["rmse"]
    main(["predict", "--checkpoint", checkpoint, "--out", str(tmp_path / "pred.json")])
    assert len(json.loads((tmp_path / "pred.json").read_text())["agents"][0]["modes"][0]["trajectory"]) == 12
    main(["plot", "--checkpoint", checkpoint, "--out", str(tmp_path / "scene.png")])
    assert (tmp_path / "scene.png").stat().st_size > 10_000
