"""End to end through the CLI: `g2a prepare` and `g2a inspect` on a fixture, and one-line errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from fixtures import fixture_config, make_airs_fixture, make_airsim_fixture, write_config

from g2a.cli import main
from g2a.data.store import read_frame_store


@pytest.fixture
def airsim_config(tmp_path: Path) -> tuple[Path, Path]:
    root = make_airsim_fixture(tmp_path / "data", public=True)  # as the public code reads AirSim-Drone
    config = fixture_config(root, "airsim", results=tmp_path / "results")
    return write_config(tmp_path / "config.yaml", config), root


def test_prepare_and_inspect(airsim_config: tuple[Path, Path], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    config, _ = airsim_config
    out = tmp_path / "results" / "fixture" / "frames"
    assert main(["prepare", "--config", str(config), "--dataset", "fixture", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == [f"wrote {out / name}.h5" for name in ("car00", "uav02", "uav03", "uav_test2")]
    assert read_frame_store(out / "uav_test2.h5").images.shape == (4, 12, 20, 3)

    assert main(["prepare", "--config", str(config), "--dataset", "fixture", "--out", str(out / "one"),
                 "--list", "uav02"]) == 0
    assert sorted(p.name for p in (out / "one").iterdir()) == ["uav02.h5"]
    capsys.readouterr()

    summary = tmp_path / "inspect.json"
    assert main(["inspect", "fixture", "--config", str(config), "--json", str(summary)]) == 0
    text = capsys.readouterr().out
    assert "class shares" in text and "Plant" in text
    report = json.loads(summary.read_text())
    assert Path(report["montage"]) == tmp_path / "results" / "fixture" / "inspect" / "montage.png"
    assert Path(report["montage"]).is_file()
    from g2a.trace import read_record

    montage, described = read_record(Path(report["montage"])), read_record(summary)  # both record their data
    assert montage.kind == described.kind == "inspect" and montage.inputs == described.inputs
    assert sorted(Path(p).name for p in montage.inputs) == ["car00.csv", "uav02.csv", "uav03.csv", "uav_test2.csv"]


def _one_line_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err and "Fix:" in err
    return err


def test_prepare_bad_input_is_one_line(airsim_config: tuple[Path, Path], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    config, root = airsim_config
    (root / "uav02/images/000001.png").unlink()
    out = tmp_path / "frames"
    argv = ["prepare", "--config", str(config), "--dataset", "fixture", "--out", str(out)]
    err = _one_line_error(argv, capsys)
    assert err.startswith(f"g2a prepare: error: {root / 'uav02.csv'}: row 2: image file "
                          "'images/000001.png' not found")  # as the list has it (relative to uav02/)
    assert sorted(p.name for p in out.iterdir()) == ["car00.h5"]  # earlier lists done, nothing half-written


def test_missing_root_is_one_line(airsim_config: tuple[Path, Path], capsys: pytest.CaptureFixture[str],
                                  tmp_path: Path) -> None:
    config, root = airsim_config
    shutil.rmtree(root)
    argv = ["inspect", "fixture", "--config", str(config), "--montage", str(tmp_path / "m.png")]
    err = _one_line_error(argv, capsys)
    assert err.startswith(f"g2a inspect: error: {root}: data set 'fixture': root folder does not exist")
    assert "g2a synth" in err


def test_airs_through_the_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = make_airs_fixture(tmp_path / "airs")
    config = write_config(tmp_path / "c.yaml", fixture_config(root, "airs", name="airs_fix"))
    out = tmp_path / "frames"
    assert main(["prepare", "--config", str(config), "--dataset", "airs_fix", "--out", str(out)]) == 0
    assert read_frame_store(out / "uav03.h5").labels is None
    (root / "uav03_test_gt.csv").write_text("")
    argv = ["inspect", "airs_fix", "--config", str(config), "--montage", str(tmp_path / "m.png")]
    err = _one_line_error(argv, capsys)
    assert "frame list 'uav03_test_gt' is empty" in err
