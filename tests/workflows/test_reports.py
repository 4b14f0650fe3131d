import json

from swift_pyg.data import scene_to_data
from swift_pyg.workflows.reports import write_graph_report, write_regime_report

from ..data.test_scene import make_scene


def test_graph_report_writes_json_markdown_and_png(tmp_path, capsys):
    datas = [scene_to_data(make_scene(n=n, seed=n)) for n in (1, 3, 5, 8, 12, 15, 20, 25)]
    result = write_graph_report(datas, tmp_path, title="unit", batch_size=3, progress=False)
    saved = json.loads((tmp_path / "graph_report.json").read_text())
    assert saved == json.loads(json.dumps(result)) and saved["scenes"] == 8
    assert saved["settings"]["graph"]["varphi"] == 3.0 and saved["settings"]["graph"]["schedule"]["iterations"] == 300
    assert "| overall | E_op |" in (tmp_path / "graph_report.md").read_text()
    assert (tmp_path / "graph_report.png").stat().st_size > 0
    assert "sigma median" in capsys.readouterr().out


def test_regime_report_writes_json_markdown_and_png(tmp_path, capsys):
    datas = [scene_to_data(make_scene(n=n, seed=n)) for n in (3, 5, 8)]
    result = write_regime_report(datas, tmp_path, title="unit", progress=False)
    assert result["scenes"] == 3 and (tmp_path / "regime_report.png").stat().st_size > 0
    assert "| overall |" in (tmp_path / "regime_report.md").read_text() and "unstable" in capsys.readouterr().out
