"""The shared figure style: units in mathtext, legends kept off the data, distinct line styles."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from emcraft.sim.plots import book_style, legend_overlap, mathtext_label, place_legends, save  # noqa: E402


def test_mathtext_label_units_and_symbols():
    assert mathtext_label("ASD [um/s^2/sqrt(Hz)]") == r"ASD [$\mu$m/s$^{2}$/$\sqrt{Hz}$]"
    assert mathtext_label("|omega_BO| [deg/s]") == r"$|\omega_{BO}|$ [deg/s]"
    assert mathtext_label("V_kep, two-body") == "V_kep, two-body"  # not a Greek name: as written
    assert mathtext_label(r"$x$ [m]") == r"$x$ [m]"  # already mathtext
    assert mathtext_label("time [s]") == "time [s]"


def test_crowded_legend_goes_outside_and_sparse_one_stays(tmp_path):
    t = np.linspace(0, 1, 200)
    with book_style():
        fig, (a, b) = plt.subplots(1, 2)
        for k in range(12):
            a.plot(t, np.sin(2 * np.pi * t + k), label=f"line {k}")
        a.legend(loc="center")
        b.plot(t, t, label="ramp")
        b.legend(loc="upper left")  # the ramp starts bottom left: upper left is free
        styles = {(ln.get_color(), ln.get_linestyle()) for ln in a.get_lines()}
        assert len(styles) == 12  # colour/line-style pairs are distinct
        place_legends(fig)
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        assert a.get_legend().get_window_extent(r).x0 >= a.get_window_extent(r).x1
        assert b.get_legend().get_window_extent(r).x0 < b.get_window_extent(r).x1  # still inside
        assert legend_overlap(a, r) == 0.0 and legend_overlap(b, r) <= 0.01
        p = save(fig, tmp_path / "f.png")
    assert p.exists() and p.stat().st_size > 1000


def test_legend_over_data_is_moved(tmp_path):
    t = np.linspace(0, 1, 300)
    fig, ax = plt.subplots()
    ax.plot(t, np.full_like(t, 0.5), label="flat")
    ax.plot(t, 1 - t, label="down")
    ax.set_ylim(0, 1)
    ax.legend(loc="center")  # on both lines
    fig.canvas.draw()
    assert legend_overlap(ax) > 0.01
    place_legends(fig)
    assert legend_overlap(ax) <= 0.01
    plt.close(fig)
