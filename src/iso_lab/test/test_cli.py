"""isolab command: help, bad input (exit 2, one line, nothing written), records, calibrate."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from iso_lab.cli import main

SUBCOMMANDS = ["calibrate", "run", "records", "bench", "demo"]


@pytest.mark.parametrize("sub", SUBCOMMANDS)
def test_every_subcommand_has_help_with_example(sub: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([sub, "--help"])
    assert exc.value.code == 0
    assert "example: isolab" in capsys.readouterr().out


def _broken_at2(tmp_path: Path, kind: str) -> Path:
    path = tmp_path / f"{kind}.AT2"
    header = ("PEER NGA STRONG MOTION DATABASE RECORD\nTest, 1/1/2000, Station, 000\n"
              "ACCELERATION TIME SERIES IN UNITS OF G\n")
    if kind == "header":
        path.write_text(header + "garbage line without the counts\n0.1 0.2 0.3\n")
    else:
        path.write_text(header + "NPTS=    5, DT=   .0100 SEC\n0.1 0.2 0.3\n")
    return path


@pytest.mark.parametrize("args,needle", [
    (["--building", "ten_story"], "invalid choice"),
    (["--config", "semi"], "invalid choice"),
    (["--excitation", "atlantis"], "atlantis"),
    (["--dt", "-0.001"], "dt must be positive"),
    (["--dt", "0"], "dt must be positive"),
    (["--duration", "0"], "duration must be positive"),
    (["--duration", "-3"], "duration must be positive"),
    (["--pga", "0"], "PGA must be positive"),
    (["--pga", "-0.2"], "PGA must be positive"),
])
def test_run_bad_input_exit_2_one_line_nothing_written(tmp_path: Path, args: list[str], needle: str) -> None:
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "iso_lab.cli", "run", "--out", str(out), *args],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("kind,needle", [("header", "NPTS"), ("count", "5")])
def test_run_broken_at2_exit_2(tmp_path: Path, kind: str, needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--excitation", str(_broken_at2(tmp_path, kind)), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0]
    assert not out.exists()


def test_run_writes_run_dir_and_refuses_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    rc = main(["run", "--config", "zeroed", "--excitation", "elcentro", "--table", "drive", "--pga", "0.1",
               "--duration", "1", "--out", str(out), "--json"])
    figures = json.loads(capsys.readouterr().out)
    assert rc == 0 and figures["outcome"] == "completed" and Path(figures["run_dir"]) == out
    assert (out / "run.json").is_file() and (out / "bag" / "metadata.yaml").is_file()
    rc = main(["run", "--out", str(out), "--duration", "1"])
    assert rc == 2 and "already holds a run" in capsys.readouterr().err


def test_records_json_lists_study_records(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["records", "--json"]) == 0
    rows = {r["key"]: r for r in json.loads(capsys.readouterr().out)["records"]}
    assert rows["elcentro"]["available"] is True
    for key in ("kobe", "jiji", "northridge_newhall", "northridge_sylmar"):
        assert key in rows
        assert rows[key]["available"] or rows[key]["substitute"]


@pytest.mark.slow
def test_calibrate_within_10_percent_of_table_7_2(capsys: pytest.CaptureFixture[str]) -> None:
    """SPEC section 9: peak-picked simulated BLWN transfer functions within 10 % of Table 7.2."""
    assert main(["calibrate", "--building", "two_story", "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)
    targets = {"passive_hz": (2.6, 10.5, 20.5), "zeroed_hz": (6.0, 13.8, 21.3)}
    for key, target in targets.items():
        assert len(fig[key]) == 3
        for f, t in zip(fig[key], target, strict=True):
            assert abs(f - t) / t <= 0.10, (key, f, t)
    assert len(fig["eig_passive_hz"]) == 3 and len(fig["eig_zeroed_hz"]) == 3


def test_run_record_without_iterated_drive_names_the_iterate_command(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    rc = main(["run", "--config", "zeroed", "--excitation", "elcentro", "--pga", "0.1", "--drives",
               str(tmp_path / "drives"), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "isolab iterate" in err and "--config zeroed" in err
    assert not out.exists()
