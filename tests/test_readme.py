"""The README's examples run as written: its shell commands and its Python snippet.

The commands are read from the README's ``sh`` blocks (continuation lines joined,
trailing comments dropped). ``make`` lines are the project's own entry points (``make
test`` is this suite, ``make reproduce`` the study, run by CI through
``reproduce --out``), so they are not run from here. The default run executes the fast
commands in-process (``main`` is the console script's function) in one empty folder, in
the README's order, and the Python snippet, and checks the numbers the README quotes;
the slow run executes every command through the shell, as a user would.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from suspension_ocp.cli import main
from suspension_ocp.road import SHIPPED_PROFILES, shipped_profile
from suspension_ocp.synthesis.covariance import closed_loop_rms

README = Path(__file__).resolve().parents[1] / "README.md"
BIN = Path(sys.executable).parent

# Commands quick enough for the default run (a second or two each, in-process).
FAST = (
    "suspension-ocp simulate --controller passive --road iso-c",
    "suspension-ocp simulate --road bump --json",
    "suspension-ocp simulate --road-file sample",
    "suspension-ocp params --write",
    "suspension-ocp simulate --vehicle vehicle.toml --road bump",
)


def _blocks(kind: str) -> list[str]:
    text = README.read_text(encoding="utf-8")
    return re.findall(rf"```{kind}\n(.*?)```", text, flags=re.DOTALL)


def readme_commands() -> list[str]:
    """Every shell command of the README, in order, without ``make`` lines."""
    out = []
    for block in _blocks("sh"):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] != "make":
                out.append(shlex.join(words))
    return out


def _fast(cmd: str) -> bool:
    return any(cmd.startswith(prefix) for prefix in FAST)


def test_the_readme_holds_the_commands_this_test_knows():
    cmds = readme_commands()
    assert len(cmds) >= 15
    missing = [p for p in FAST if not any(c.startswith(p) for c in cmds)]
    assert not missing, f"README lost the fast commands {missing}; update FAST"
    assert all(c.split()[0] in ("suspension-ocp", "python") for c in cmds), cmds


def test_fast_readme_commands_run_as_written(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    outputs = {}
    for cmd in (c for c in readme_commands() if _fast(c)):
        code = main(shlex.split(cmd)[1:])
        out = capsys.readouterr()
        assert code == 0, f"{cmd}: {out.err}"
        outputs[cmd] = out.out
    bump = next(v for k, v in outputs.items() if k.endswith("--road bump --json"))
    assert bump.endswith("}\n")  # one JSON object, ending the line
    json.loads(bump)
    assert (tmp_path / "run.png").stat().st_size > 10_000
    assert (tmp_path / "vehicle.toml").is_file()


def _table_value(text: str, key: str) -> float:
    return float(next(line.split()[1] for line in text.splitlines()
                      if line.split()[:1] == [key]))


def test_readme_snippet_and_its_numbers_tell_one_story(tmp_path, capsys, monkeypatch):
    """The snippet gives the CLI's number (seed 0) and the stationary RMS 4.66 m/s^2; the
    README quotes both record values as the CLI gives them (seed 0, and seed 2024, Table 5's
    PS row). The stationary value is checked against the Lyapunov equation of
    ``closed_loop_rms`` (an independent computation); the records' values against the CLI."""
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    (snippet,) = _blocks("python")
    ns: dict = {}
    exec(compile(snippet, "README.md", "exec"), ns)  # noqa: S102 - the README's own code
    first = readme_commands()[0]
    assert main(shlex.split(first)[1:]) == 0
    cli = _table_value(capsys.readouterr().out, "rms_body_accel")
    snippet_value = ns["result"].metrics["rms_body_accel"]
    assert snippet_value == pytest.approx(cli, rel=1e-5)
    stationary = ns["spectral_rms"](ns["psd"]["body_accel [m/s^2]"], ns["H"].frequency_hz)
    lyapunov = closed_loop_rms(ns["lin"], np.zeros((1, ns["lin"].n_states)), roughness="C",
                               speed=10.0)["body_accel"]
    assert stationary == pytest.approx(lyapunov, rel=5e-3)
    assert round(stationary, 2) == 4.66
    assert main(shlex.split(first)[1:-1] + ["2024"]) == 0
    table5 = _table_value(capsys.readouterr().out, "rms_body_accel")
    text = README.read_text(encoding="utf-8")
    for quoted in (f"{snippet_value:.2f} m/s^2", "4.66 m/s^2", f"{table5:.2f} m/s^2"):
        assert quoted in text


def test_the_sample_road_is_shipped_and_documented():
    assert SHIPPED_PROFILES == ("sample",)
    path = shipped_profile("sample")
    lines = path.read_text(encoding="utf-8").splitlines()
    rows = [ln.split(",") for ln in lines if ln and not ln.startswith(("#", "distance"))]
    assert float(rows[0][0]) == 0.0 and float(rows[-1][0]) == pytest.approx(150.0)
    assert "Synthetic, not measured" in lines[1]


@pytest.mark.slow
def test_every_readme_command_runs_as_written_in_a_shell(tmp_path):
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
               MPLBACKEND="Agg")
    for cmd in readme_commands():
        proc = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, env=env, capture_output=True,
                              text=True, timeout=3600)
        assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
