"""Report-ready time-domain figures: units, reference lines, bump zoom, legends, titles."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from suspension_ocp.cli import main  # noqa: E402
from suspension_ocp.plotting import plot_metric_bars, plot_time_series  # noqa: E402
from suspension_ocp.road import bump_road, iso8608_road  # noqa: E402
from suspension_ocp.sim.simulate import simulate  # noqa: E402
from suspension_ocp.studies.designs import build_design  # noqa: E402

# Table 4: m_s, m_u (kg); g the standard gravity (m/s^2, CGPM 1901).
M_S, M_U, G = 5580.0, 460.0, 9.80665
ONSET, LENGTH, SPEED = 1.5, 0.6, 10.0


@pytest.fixture(scope="module")
def bump_runs():
    road = bump_road(onset=ONSET, length=LENGTH, speed=SPEED, duration=5.0, dt=1e-3)
    out = []
    for name in ("passive", "lqr"):
        d = build_design(name, ideal_force=True)
        out.append(simulate(d.plant, d.controller, road))
    return out


def _panel(fig, name):
    return next(ax for ax in fig.axes if ax.get_ylabel().startswith(name))


def test_bump_figure_is_zoomed_on_the_bump_and_titled_with_it(bump_runs):
    fig = plot_time_series(bump_runs)
    end = ONSET + LENGTH / SPEED
    assert fig.axes[0].get_xlim() == pytest.approx((ONSET - 0.5, end + 1.5))
    title = fig._suptitle.get_text()
    assert "0.11 m x 0.6 m bump" in title and "10 m/s" in title and "passive" in title
    full = plot_time_series(bump_runs, time_window=None)
    assert full.axes[0].get_xlim()[1] > 4.9


def test_lengths_in_mm_forces_in_kn_and_every_panel_labelled(bump_runs):
    fig = plot_time_series(bump_runs)
    for ax in fig.axes:
        if ax.get_lines():
            assert ax.get_ylabel(), "panel without a label"
    defl = _panel(fig, "suspension deflection")
    assert defl.get_ylabel().endswith("[mm]")
    line = defl.get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(),
                               1e3 * bump_runs[0].signal("suspension_deflection"))
    load = _panel(fig, "dynamic tire load")
    assert load.get_ylabel().endswith("[kN]")
    np.testing.assert_allclose(load.get_lines()[0].get_ydata(),
                               1e-3 * bump_runs[0].signal("dynamic_tire_load"))


def test_lift_off_line_is_the_static_wheel_load_and_the_force_envelope_holds(bump_runs):
    fig = plot_time_series(bump_runs)
    load = _panel(fig, "dynamic tire load")
    levels = [ln.get_ydata()[0] for ln in load.get_lines() if "lift-off" in ln.get_label()]
    assert levels == [pytest.approx((M_S + M_U) * G * 1e-3, rel=1e-12)]
    force = _panel(fig, "actuator force")
    env = sorted(ln.get_ydata()[0] for ln in force.get_lines()
                 if ln.get_linestyle() == "--")
    assert len(env) == 2 and env[0] == pytest.approx(-env[1])
    # the LQR saturates on this bump: its force reaches the envelope and never leaves it
    peak = np.max(np.abs(bump_runs[1].signal("actuator_force"))) * 1e-3
    assert env[1] * (1 - 1e-3) <= peak <= env[1] * (1 + 1e-9)


def test_legends_cover_no_data(bump_runs):
    fig = plot_time_series(bump_runs)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [lg.get_window_extent(renderer) for lg in fig.legends]
    boxes += [ax.get_legend().get_window_extent(renderer) for ax in fig.axes
              if ax.get_legend() is not None]
    assert boxes
    for box in boxes:
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer)), ax.get_ylabel()


def test_iso_road_title_names_class_speed_and_seed():
    d = build_design("passive")
    road = iso8608_road("C", speed=SPEED, duration=1.0, dt=1e-3, seed=4)
    fig = plot_time_series([simulate(d.plant, d.controller, road)])
    assert "ISO 8608 class C road at 10 m/s (seed 4)" in fig._suptitle.get_text()
    assert fig.axes[0].get_xlim()[1] >= 1.0 - 1e-9  # not zoomed


def test_metric_bars_draw_mm_and_kn_with_labels():
    table = {"PS": {"rms_body_accel": 1.0, "rms_suspension_deflection": 0.004,
                    "rms_dynamic_tire_load": 2500.0}}
    fig = plot_metric_bars(table)
    heights = [ax.patches[0].get_height() for ax in fig.axes]
    assert heights == pytest.approx([1.0, 4.0, 2.5])
    assert [ax.get_ylabel()[-4:] for ax in fig.axes] == ["s^2]", "[mm]", "[kN]"]


def test_simulate_plot_says_where_it_wrote_and_json_ends_with_a_newline(capsys, tmp_path):
    png = tmp_path / "run.png"
    assert main(["simulate", "--road", "bump", "--duration", "3", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert f"wrote the figure {png.resolve()}" in out
    assert main(["simulate", "--road", "bump", "--duration", "3", "--json", "--plot",
                 str(png)]) == 0
    cap = capsys.readouterr()
    assert cap.out.endswith("}\n")
    json.loads(cap.out)
    assert f"wrote the figure {png.resolve()}" in cap.err
