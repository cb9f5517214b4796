"""Fixed figure margins (quakedrive.plots.layout) and the paper's figure queue (studies.figures)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from quakedrive.plots.layout import figure, suptitle
from quakedrive.studies.figures import COST, Outputs, _split


def _inches(ax, fig):
    """(left, bottom, right, top) of an axes [in] from the figure's lower left corner."""
    b = ax.get_position()
    w, h = fig.get_size_inches()
    return b.x0 * w, b.y0 * h, b.x1 * w, b.y1 * h


def test_margins_and_gaps_are_the_inches_asked_for():
    fig, axes = figure(2, 3, (9.0, 6.0), left=1.0, right=0.5, bottom=0.7, top=0.4,
                       wspace=0.6, hspace=0.8)  # fmt: skip
    assert axes.shape == (2, 3)
    x0, _, _, y1 = _inches(axes[0, 0], fig)
    _, y0, x1, _ = _inches(axes[1, 2], fig)
    assert (x0, y0) == pytest.approx((1.0, 0.7))
    assert (9.0 - x1, 6.0 - y1) == pytest.approx((0.5, 0.4))
    # the gap between neighbours, and equal panel sizes: 3 widths + 2 gaps fill the width
    gap_x = _inches(axes[0, 1], fig)[0] - _inches(axes[0, 0], fig)[2]
    gap_y = _inches(axes[0, 0], fig)[1] - _inches(axes[1, 0], fig)[3]
    assert (gap_x, gap_y) == pytest.approx((0.6, 0.8))
    widths = {round(_inches(a, fig)[2] - _inches(a, fig)[0], 9) for a in axes.flat}
    assert widths == {round((9.0 - 1.5 - 2 * 0.6) / 3, 9)}


def test_margins_that_leave_no_room_are_an_error():
    with pytest.raises(ValueError, match="no room"):
        figure(1, 4, (3.0, 3.0), wspace=1.0)


def test_suptitle_moves_every_panel_down_by_its_room():
    fig, axes = figure(2, 2, (6.0, 5.0), top=0.2)
    before = [_inches(a, fig) for a in axes.flat]
    suptitle(fig, axes, "title", room=0.4)
    after = [_inches(a, fig) for a in axes.flat]
    assert after[0][3] == pytest.approx(5.0 - 0.2 - 0.4)  # top row's upper edge
    for (_, b0, _, _), (_, b1, _, _) in zip(before, after, strict=True):
        assert b1 <= b0 + 1e-12  # nothing moves up
    assert after[2][1] == pytest.approx(before[2][1])  # the bottom edge stays
    assert fig.get_suptitle() == "title"


def _line(k):
    def build():
        fig, axes = figure(1, 1, (3.0, 2.0))
        axes[0, 0].plot(np.arange(10.0), np.arange(10.0) ** (1 + 0.1 * k))
        axes[0, 0].set_xlabel("x [s]")
        return fig

    return build


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork only")
def test_two_workers_write_the_same_pngs_as_one(tmp_path):
    files = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        out.mkdir()
        o = Outputs(out)
        for k in range(5):
            o.save(_line(k), f"f{k}", f"caption {k}")
        o.draw(workers)
        assert o.queue == [] and list(o.figures) == [f"f{k}" for k in range(5)]
        files[workers] = {p.name: p.read_bytes() for p in sorted(out.glob("*.png"))}
    assert len(files[1]) == 5
    assert files[1] == files[2]


def _fails_in_a_child():
    """A figure builder that raises in any process but this one (a forked child)."""
    parent = os.getpid()

    def build():
        if os.getpid() != parent:
            raise RuntimeError("child broke")
        return _line(0)()

    return build


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork only")
def test_a_failing_child_is_redrawn_here(tmp_path):
    fails_in_child = _fails_in_a_child()
    o = Outputs(tmp_path)
    o.save(fails_in_child, "a", "a")
    o.save(fails_in_child, "b", "b")
    o.draw(2)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["a.png", "b.png"]


def test_split_balances_the_drawing_cost():
    jobs = [(s, None) for s in ("fig12_response", "fig10_inputs", "x1", "x2", "x3", "x4")]
    a, b = _split(jobs)
    assert sorted(j[0] for j in a + b) == sorted(j[0] for j in jobs)
    cost = [sum(COST.get(j[0], 1.0) for j in share) for share in (a, b)]
    assert cost == [5.0, 4.5]  # {fig12 4, x4 1} and {fig10 1.5, x1-x3 1 each}: the best split


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork only")
def test_figures_drawn_behind_are_the_same_and_finished_by_draw(tmp_path):
    """draw_behind: a forked child draws while this process goes on; the next draw (or
    finish) waits for it; the PNGs are those drawn here."""
    here, behind = tmp_path / "here", tmp_path / "behind"
    here.mkdir()
    behind.mkdir()
    o = Outputs(here)
    for k in range(3):
        o.save(_line(k), f"f{k}", f"caption {k}")
    o.draw()
    b = Outputs(behind)
    for k in range(2):
        b.save(_line(k), f"f{k}", f"caption {k}")
    b.draw_behind()
    assert b.queue == [] and len(b._behind) == 1
    b.save(_line(2), "f2", "caption 2")
    b.draw(2)
    assert b._behind == []
    got = {p.name: p.read_bytes() for p in sorted(behind.glob("*.png"))}
    assert got == {p.name: p.read_bytes() for p in sorted(here.glob("*.png"))}


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork only")
def test_a_failing_child_behind_is_redrawn_here(tmp_path):
    fails_in_child = _fails_in_a_child()
    o = Outputs(tmp_path)
    o.save(fails_in_child, "a", "a")
    o.draw_behind()
    o.finish()
    assert [p.name for p in tmp_path.glob("*.png")] == ["a.png"]
