"""Every subcommand with bad inputs of every class: exit 2, one line on stderr, no traceback.

The table below is what ``docs/testing.md`` counts ("Bad input"). Each case runs
``main(argv)`` in this process (the console script is the same function, checked
once by a subprocess at the end), captures stderr and asserts: exit status 2,
exactly one line, no ``Traceback``, and a fragment naming what is wrong. Output
cases also assert that nothing was written.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from suspension_ocp import VehicleParams
from suspension_ocp.cli import main

# The required keys of a [vehicle] table, at the paper's values (bump stops left to the rule).
PAPER_VEHICLE = {k: v for k, v in VehicleParams.paper().to_dict().items()
                 if not k.startswith("bump_stop")}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Bad and good input files, and places outputs cannot go."""
    d = tmp_path_factory.mktemp("cli_inputs")
    f = {}

    def put(name, text, binary=False):
        path = d / name
        path.write_bytes(text) if binary else path.write_text(text, encoding="utf-8")
        f[name] = str(path)

    def vehicle(**change):
        # A complete [vehicle] table (the paper's required keys) with some changed.
        table = {k: repr(v) for k, v in PAPER_VEHICLE.items()}
        table.update(change)
        return "[vehicle]\n" + "".join(f"{k} = {v}\n" for k, v in table.items())

    put("neg.toml", vehicle(sprung_mass="-5.0"))
    put("text.toml", vehicle(sprung_mass='"heavy"'))
    put("bool.toml", vehicle(sprung_mass="true"))
    put("nan.toml", vehicle(travel_limit="nan"))
    put("syntax.toml", "[vehicle\n")
    put("table.toml", "[wheels]\nx = 1\n")
    put("key.toml", vehicle(spring_mass="1.0"))
    put("partial.toml", "[vehicle]\nsprung_mass = 500.0\n")
    put("latin1.toml", ("# Fahrzeug \xfcber\n" + vehicle()).encode("latin-1"), binary=True)
    put("stiff_tire.toml", vehicle(tire_stiffness="1e12"))
    put("very_stiff_tire.toml", vehicle(tire_stiffness="3.8e9"))
    put("good.csv", "distance,height\n0,0\n5,0.01\n10,0\n")
    put("underscore.csv", "0,0\n1,1_000\n2,0\n")
    put("typo_first.csv", "0,0.O1\n1,0\n2,0\n")
    put("one_row.csv", "distance,height\n0,0\n")
    put("backwards.csv", "0,0\n2,0\n1,0\n")
    put("three.csv", "0,0,0\n1,0,0\n")
    put("latin1.csv", "distance,h\xf6he\n0,0\n1,0\n".encode("latin-1"), binary=True)
    put("a_file", "not a folder\n")
    foreign = d / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious\n")
    f["foreign"] = str(foreign)
    f["dir"] = str(d)
    f["missing"] = str(d / "nothere.toml")
    return f


# (class, argv with {file} placeholders, fragment of the one error line)
CASES = [
    # --- malformed numbers: not a number, Python-only syntax
    ("malformed number", "simulate --speed fast", "--speed"),
    ("malformed number", "simulate --speed 1_0", "--speed"),
    ("malformed number", "simulate --duration 1e", "--duration"),
    ("malformed number", "simulate --seed 1.5", "--seed"),
    ("malformed number", "simulate --store-every 2.5", "--store-every"),
    ("malformed number", "simulate --store-every ten", "--store-every"),
    ("malformed number", "simulate --noise-seed 0x10 --sensor-noise body_accel=1", "--noise-seed"),
    ("malformed number", "margins --min-phase-margin-deg 4five", "--min-phase-margin-deg"),
    ("malformed number", "tune --pareto two", "--pareto"),
    ("malformed number", "reproduce --seeds many", "--seeds"),
    ("malformed number", "reproduce --sweep-seeds 2.5", "--sweep-seeds"),
    ("malformed number", "bound --road-dt 0,01", "--road-dt"),
    ("malformed number", "export --speed ten", "--speed"),
    ("malformed number", "frequency --f-max lots --out {dir}/fq", "--f-max"),
    ("malformed number", "frequency --points 8.5 --out {dir}/fq", "--points"),
    # --- non-finite numbers
    ("non-finite number", "simulate --speed nan", "finite"),
    ("non-finite number", "simulate --duration inf", "finite"),
    ("non-finite number", "simulate --road-dt nan", "finite"),
    ("non-finite number", "simulate --sensor-noise body_accel=nan", "finite"),
    ("non-finite number", "margins --min-gain-margin-db nan", "--min-gain-margin-db"),
    ("non-finite number", "margins --min-phase-margin-deg nan", "--min-phase-margin-deg"),
    ("non-finite number", "margins --min-delay-margin-ms inf", "--min-delay-margin-ms"),
    ("non-finite number", "margins --max-sensitivity-peak nan", "--max-sensitivity-peak"),
    ("non-finite number", "tune --max-deflection-rms nan", "--max-deflection-rms"),
    ("non-finite number", "tune --max-tire-load-rms inf", "--max-tire-load-rms"),
    ("non-finite number", "tune --max-force-rms -inf", "--max-force-rms"),
    ("non-finite number", "tune --design fpl --force-rms nan", "--force-rms"),
    ("non-finite number", "bound --duration nan", "finite"),
    ("non-finite number", "export --speed inf", "finite"),
    ("non-finite number", "frequency --f-min nan --out {dir}/fq", "finite"),
    ("non-finite number", "simulate --vehicle {nan.toml}", "travel_limit must be finite"),
    # --- numbers out of range
    ("out of range", "simulate --speed 0", "--speed"),
    ("out of range", "reproduce --seeds 1", "--seeds"),
    ("out of range", "reproduce --road-dt 0", "--road-dt"),
    ("out of range", "reproduce --road-dt 0.5", "--road-dt"),
    ("unknown name", "reproduce --road-method white", "--road-method"),
    ("unknown name", "simulate --road-method white", "--road-method"),
    ("conflict", "simulate --road bump --road-method spectral", "--road-method"),
    ("conflict", "simulate --road-file sample --road-method filtered-noise",
     "--road-method"),
    ("malformed number", "reproduce --run-in soon", "--run-in"),
    ("out of range", "reproduce --run-in -1", "--run-in"),
    ("non-finite number", "reproduce --run-in inf", "--run-in"),
    ("out of range", "reproduce --sweep-seeds 0", "--sweep-seeds"),
    ("out of range", "simulate --speed -3", "--speed"),
    ("out of range", "simulate --duration -1", "--duration"),
    ("out of range", "simulate --duration 0", "--duration"),
    ("out of range", "simulate --road-dt 0", "--road-dt"),
    ("out of range", "simulate --seed -1", "--seed"),
    ("out of range", "simulate --store-every 0", "--store-every"),
    ("out of range", "simulate --store-every -4", "--store-every"),
    ("out of range", "simulate --noise-seed -1 --sensor-noise body_accel=1", "--noise-seed"),
    ("out of range", "simulate --sensor-noise body_accel=-0.1", ">= 0"),
    ("out of range", "margins --min-gain-margin-db -6", "--min-gain-margin-db"),
    ("out of range", "margins --min-phase-margin-deg -1", "--min-phase-margin-deg"),
    ("out of range", "margins --min-delay-margin-ms -5", "--min-delay-margin-ms"),
    ("out of range", "margins --max-sensitivity-peak 0.5", "--max-sensitivity-peak"),
    ("out of range", "margins --speed 0", "--speed"),
    ("out of range", "tune --max-deflection-rms 0", "--max-deflection-rms"),
    ("out of range", "tune --max-force-rms -1", "--max-force-rms"),
    ("out of range", "tune --pareto -1", "--pareto"),
    ("out of range", "tune --design fpl --force-rms 0", "--force-rms"),
    ("out of range", "tune --design fpl --speed 0", "--speed"),
    ("out of range", "tune --design fpl --min-phase-margin-deg 200", "phase"),
    ("out of range", "bound --duration -2", "--duration"),
    ("out of range", "frequency --points 1 --out {dir}/fq", "--points"),
    ("out of range", "frequency --f-max 600 --out {dir}/fq", "--f-max"),
    ("out of range", "frequency --f-min 10 --f-max 5 --out {dir}/fq", "--f-max"),
    ("out of range", "frequency --f-min 0 --out {dir}/fq", "--f-min"),
    ("out of range", "simulate --vehicle {neg.toml}", "sprung_mass must be > 0 kg"),
    # --- unknown names and choices
    ("unknown name", "simulate --controller mpc", "--controller"),
    ("unknown name", "simulate --road iso-z", "--road"),
    ("unknown name", "simulate --tire soft", "--tire"),
    ("unknown name", "simulate --spede 10", "--spede"),
    ("unknown name", "simulate --sensor-noise bodyaccel=0.1", "bodyaccel"),
    ("unknown name", "margins --road file:x.csv", "--road"),
    ("unknown name", "margins --loop spool", "--loop"),
    ("output path", "tune --save-design {dir}/tuned.txt", "--save-design"),
    ("unknown name", "margins --loop", "--loop"),
    ("unknown name", "tune --road file:x.csv", "--road"),
    ("unknown name", "export --road iso-z", "--road"),
    ("unknown name", "export --controller mpc", "--controller"),
    ("unknown name", "frequency --controller passive,mpc --out {dir}/fq", "--controller"),
    ("unknown name", "frequency --road iso-z --out {dir}/fq", "--road"),
    ("unknown name", "frobnicate", "frobnicate"),
    ("unknown name", "", "COMMAND"),
    ("unknown name", "simulate --vehicle {table.toml}", "unknown table"),
    ("unknown name", "simulate --vehicle {key.toml}", "spring_mass"),
    ("input file", "simulate --vehicle {partial.toml}", "missing key(s) unsprung_mass"),
    # --- conflicting, inapplicable or malformed options (nothing ignored silently)
    ("conflict", "simulate --road bump --road-file {good.csv}", "--road"),
    ("conflict", "bound --road iso-c --road-file {good.csv}", "--road"),
    ("conflict", "simulate --road bump --seed 3", "--seed"),
    ("conflict", "simulate --road-file {good.csv} --seed 3", "--seed"),
    ("conflict", "simulate --noise-seed 3", "--noise-seed"),
    ("conflict", "simulate --sensor-noise body_accel=1,body_accel=2", "twice"),
    ("conflict", "simulate --sensor-noise body_accel:0.5", "name=std"),
    ("conflict", "margins --controller passive", "active controller"),
    ("conflict", "margins --loop hydraulic --controller passive", "active controller"),
    ("out of range", "margins --loop hydraulic --min-delay-margin-ms -1",
     "--min-delay-margin-ms"),
    ("conflict", "export --controller passive", "no controller"),
    ("conflict", "actuator", "nothing to do"),
    ("conflict", "frequency --controller lqr,lqr --out {dir}/fq", "twice"),
    ("conflict", "frequency --road bump --out {dir}/fq", "random road"),
    ("conflict", "frequency --controller lqr", "--out"),
    ("conflict", "frequency --vehicle car --design {missing} --out {dir}/fq", "not both"),
    ("conflict", "tune --design fpl --pareto 3", "--pareto"),
    ("conflict", "tune --design fpl --robust", "--robust"),
    ("conflict", "tune --design fpl --period 0.001", "--period"),
    ("conflict", "tune --design fpl --method lmi", "--method"),
    ("conflict", "tune --tune-lqg-weights", "--tune-lqg-weights"),
    ("conflict", "simulate --fault delay:0.001 --fault delay:0.002", "more than once"),
    ("conflict", "simulate --ideal-force --controller lqr --fault valve@1", "hydraulic"),
    ("conflict", "faults --controller passive", "active controller"),
    # --- fault specs (simulate --fault, faults --fault)
    ("fault spec", "simulate --fault wobble:body_accel", "unknown kind"),
    ("fault spec", "simulate --fault bias:body_accel", "=VALUE"),
    ("fault spec", "simulate --fault stuck:body_accel@-1", "--fault"),
    ("fault spec", "simulate --fault dropout:body_accel@1", "+DURATION"),
    ("fault spec", "simulate --fault delay:0.5", "0 .. 0.02"),
    ("fault spec", "simulate --fault supply:2@1", "[0, 1)"),
    ("fault spec", "simulate --fault bias:bodyaccel=1@0", "bodyaccel"),
    ("fault spec", "faults --fault noise:body_accel=nan", "--fault"),
    ("fault spec", "faults --fault valve:1@1", "only @START"),
    ("fault spec", "faults --ideal-force --controller lqr --fault delay:0.0015", "whole number"),
    # --- input files: missing, not a file, not UTF-8, malformed, wrong values
    ("input file", "simulate --vehicle {missing}", "cannot read"),
    ("input file", "simulate --vehicle {dir}", "folder"),
    ("input file", "simulate --vehicle /dev/zero", "not a regular file"),
    ("input file", "margins --vehicle {latin1.toml}", "not UTF-8"),
    ("input file", "simulate --vehicle {syntax.toml}", "not valid TOML"),
    ("input file", "tune --vehicle {text.toml}", "sprung_mass must be a number"),
    ("input file", "actuator --report --vehicle {bool.toml}", "sprung_mass must be a number"),
    ("input file", "tune --design fpl --vehicle {neg.toml}", "sprung_mass must be > 0 kg"),
    ("input file", "simulate --road-file {missing}", "cannot read"),
    ("input file", "simulate --road-file {dir}", "folder"),
    ("input file", "bound --road-file /dev/zero", "not a regular file"),
    ("input file", "simulate --road-file {latin1.csv}", "not UTF-8"),
    ("input file", "simulate --road-file {underscore.csv}", "'1_000'"),
    ("input file", "simulate --road-file {typo_first.csv}", "'0.O1'"),
    ("input file", "simulate --road-file {one_row.csv}", "at least 2 data rows"),
    ("input file", "simulate --road-file {backwards.csv}", "strictly increasing"),
    ("input file", "simulate --road file:{three.csv}", "expected 2 columns"),
    ("input file", "frequency --vehicle {missing} --out {dir}/fq", "cannot read"),
    ("input file", "simulate --road-file {good.csv} --duration 5", "duration must be <="),
    # --- output paths, checked before any work
    ("output path", "simulate --plot {a_file}/fig.png", "is a file"),
    ("output path", "simulate --plot {dir}/fig.xyz", "--plot must end in"),
    ("output path", "simulate --plot {dir}", "--plot must end in"),
    ("output path", "simulate --plot {dir}/sub.png/", "--plot"),
    ("output path", "simulate --save {dir}/out.txt", "--save must end in .npz"),
    ("output path", "simulate --save {a_file}/out.npz", "is a file"),
    ("output path", "simulate --save {dir}/run", "--save must end in .npz"),
    ("output path", "params --write {a_file}/p.toml", "is a file"),
    ("output path", "params --write {dir}/p.txt", "--write must end in .toml"),
    ("output path", "actuator --report --figures {a_file}", "is a file"),
    ("output path", "reproduce --out {a_file}", "is a file"),
    ("output path", "reproduce --out {a_file}/results", "is a file"),
    ("output path", "reproduce --out {foreign}", "another program"),
    ("output path", "tune --pareto 3 --out {foreign}", "another program"),
    ("output path", "tune --pareto 3 --out {a_file}", "is a file"),
    ("output path", "tune --design fpl --out {foreign}", "another program"),
    ("output path", "tune --design fpl --out {a_file}", "is a file"),
    ("output path", "export --out {foreign}", "another program"),
    ("output path", "export --out {a_file}/x", "is a file"),
    ("output path", "frequency --out {foreign}", "another program"),
    ("output path", "frequency --out {a_file}", "is a file"),
    # --- runs that cannot be done: memory, an unresolved bump, an ill-posed plant
    ("resource or physics", "simulate --duration 1e7", "GiB"),
    ("resource or physics", "simulate --road bump --duration 1e9", "GiB"),
    ("resource or physics", "bound --duration 1e7", "GiB"),
    ("resource or physics", "simulate --road bump --road-dt 0.1", "resolve the bump"),
    ("resource or physics", "simulate --road bump --duration 0.5", "whole bump"),
    ("resource or physics", "margins --controller lqr --vehicle {stiff_tire.toml}",
     "ill-conditioned"),
    # --- runs that are not physical: the divergence guard's one line
    # the paper's road (9): its white road velocity into a 3.8e9 N/m tire
    ("resource or physics", "simulate --vehicle {very_stiff_tire.toml} --duration 1 "
     "--road-method filtered-noise",
     "dynamic_tire_load"),
    ("resource or physics", "simulate --road iso-h --duration 1", "not physical"),
    ("resource or physics", "simulate --controller lqg --ideal-force --duration 0.5 "
     "--sensor-noise body_accel=1e308", "not physical"),
    ("output path", "faults --out {a_file}", "is a file"),
    ("output path", "faults --out {foreign}", "another program"),
]


def _argv(template: str, files: dict[str, str]) -> list[str]:
    out = []
    for part in template.split():
        for key, value in files.items():
            part = part.replace("{" + key + "}", value)
        out.append(part)
    return out


@pytest.mark.parametrize(("kind", "template", "fragment"), CASES,
                         ids=[f"{k}: {t}" for k, t, _ in CASES])
def test_bad_input_exits_2_with_one_line(capsys, files, kind, template, fragment):
    before = sorted(os.listdir(files["dir"]))
    code = main(_argv(template, files))
    err = capsys.readouterr().err
    assert code == 2, err
    # a run that compiles its loop first says so (once per machine, a cold cache): that
    # note is not part of the error
    lines = [ln for ln in err.splitlines() if not ln.startswith("suspension_ocp: compiling")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert fragment in lines[0], lines[0]
    assert lines[0].startswith("suspension-ocp")
    # nothing was written next to the inputs (outputs are checked before any work)
    assert sorted(os.listdir(files["dir"])) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_folder_is_refused_before_work(capsys, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        for argv in (["simulate", "--plot", str(locked / "f.png")],
                     ["reproduce", "--out", str(locked / "results")]):
            assert main(argv) == 2
            err = capsys.readouterr().err
            assert len(err.splitlines()) == 1 and "not writable" in err
    finally:
        locked.chmod(0o700)


def test_every_class_of_bad_input_is_tried_on_several_commands():
    kinds: dict[str, set[str]] = {}
    for kind, template, _ in CASES:
        kinds.setdefault(kind, set()).add(template.split()[0] if template else "")
    assert len(kinds) == 9
    assert all(len(cmds) >= 2 for cmds in kinds.values()), kinds
    # every subcommand is in the table
    assert {"simulate", "params", "actuator", "margins", "tune", "bound", "export",
            "reproduce", "frequency", "faults"} <= set().union(*kinds.values())


def test_help_shows_every_option_with_help_text_and_its_default(capsys):
    from suspension_ocp.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        for action in p._actions:
            assert action.help, (name, action.dest)
        text = p.format_help()
        for action in p._actions:
            if action.default not in (None, False, "==SUPPRESS==") and action.option_strings:
                assert f"(default: {action.default})" in " ".join(text.split()), (
                    name, action.dest)
    assert main(["simulate", "--help"]) == 0
    assert "default passive" in " ".join(capsys.readouterr().out.split())


def test_save_without_npz_suffix_writes_nothing_and_a_good_run_writes_exactly_it(capsys,
                                                                               tmp_path):
    good = tmp_path / "sub" / "run.npz"  # a missing folder is created
    assert main(["simulate", "--duration", "1.5", "--road", "bump", "--save", str(good),
                 "--plot", str(tmp_path / "sub" / "fig.svg")]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in good.parent.iterdir()) == ["fig.svg", "run.npz"]


@pytest.mark.parametrize("argv", [
    ["margins", "--min-gain-margin-db", "nan"],
    # scipy warns on the way to this error: the warning must not add lines
    ["margins", "--controller", "lqr", "--vehicle", "{stiff_tire.toml}"],
])
def test_console_script_prints_one_line(files, argv):
    proc = subprocess.run([sys.executable, "-m", "suspension_ocp",
                           *_argv(" ".join(argv), files)], capture_output=True, text=True,
                          timeout=300, cwd=Path(__file__).parent)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
