"""The legibility rule itself: each part of it fails on a figure made to break it."""

import matplotlib

matplotlib.use("Agg")

import pytest
from matplotlib.figure import Figure

from fest.teaching.legibility import CELL_WIDTH_PX, MIN_TEXT_PX, check_legibility


def _figure(width: float = 4.0, height: float = 3.0) -> tuple[Figure, object]:
    fig = Figure(figsize=(width, height))
    ax = fig.subplots()
    ax.set_axis_off()
    return fig, ax


def test_a_plain_figure_is_legible() -> None:
    fig, ax = _figure()
    ax.text(0.2, 0.5, "one", fontsize=10)
    ax.text(0.6, 0.5, "two", fontsize=10)
    report = check_legibility(fig, dpi=100)
    assert report.ok, report
    assert report.min_text_px == pytest.approx(10 * 100 / 72)
    assert report.scale == 1.0


def test_small_text_fails() -> None:
    fig, ax = _figure()
    ax.text(0.5, 0.5, "tiny", fontsize=5)  # 5 pt at 100 dpi: 6.9 px
    report = check_legibility(fig, dpi=100)
    assert report.problems == ("text 'tiny' is 6.9 px high (< 9 px)",)


def test_a_wide_figure_is_measured_scaled_down_to_the_cell() -> None:
    fig, ax = _figure(width=20.0)  # 2,000 px at 100 dpi: shown at half size
    ax.text(0.5, 0.5, "ten point", fontsize=10)
    report = check_legibility(fig, dpi=100)
    assert report.scale == pytest.approx(CELL_WIDTH_PX / 2000)
    assert report.min_text_px == pytest.approx(10 * 100 / 72 / 2)
    assert not report.ok
    assert check_legibility(fig, dpi=100, cell_width_px=2000).ok


def test_overlapping_texts_fail() -> None:
    fig, ax = _figure()
    ax.text(0.5, 0.5, "first label", fontsize=10)
    ax.text(0.52, 0.51, "second label", fontsize=10)
    assert check_legibility(fig, dpi=100).problems == (
        "text 'first label' and text 'second label' overlap",)


def test_text_outside_the_figure_fails() -> None:
    fig, ax = _figure()
    ax.text(0.95, 0.5, "runs off the right edge", fontsize=10)
    assert check_legibility(fig, dpi=100).problems == (
        "text 'runs off the right edge' runs outside the figure",)


def test_text_cut_by_its_axes_fails() -> None:
    fig = Figure(figsize=(4, 3))
    ax = fig.add_axes((0.1, 0.1, 0.5, 0.5))
    ax.set_axis_off()
    ax.text(0.9, 0.5, "clipped label", fontsize=10, clip_on=True)
    assert check_legibility(fig, dpi=100).problems == ("text 'clipped label' is cut by its axes",)


def test_a_legend_over_the_data_fails_and_one_beside_it_passes() -> None:
    fig = Figure(figsize=(5, 4))
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label="diagonal")
    ax.tick_params(labelsize=10)
    ax.legend(loc="center", fontsize=10)
    assert "legend covers data ('diagonal')" in check_legibility(fig, dpi=100).problems
    ax.legend(loc="upper left", fontsize=10)
    assert check_legibility(fig, dpi=100).ok


def test_a_hidden_axis_has_no_tick_labels_to_check() -> None:
    fig, ax = _figure()
    ax.set_xlim(0, 10**6)  # its (hidden) tick labels would be small and crowded
    assert check_legibility(fig, dpi=100, min_text_px=100).ok


def test_the_threshold_is_nine_pixels() -> None:
    assert MIN_TEXT_PX == 9.0
