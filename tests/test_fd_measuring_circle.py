"""baselines/fd_measuring_circle.py: the circle's scan density of a start configuration."""
import numpy as np

from baseline_scripts import load_baseline

circle = load_baseline("fd_measuring_circle")


def test_two_rows_at_half_a_metre_read_their_chords():
    # rows at y = W/2 +- 0.5 with spacing a along x: each row weighs its chord 2 sqrt(1 - 0.25) / a
    a, length = 0.5, 28.0
    xs = np.arange(0.0, length, a) + 0.1
    positions = np.r_[np.c_[xs, np.full_like(xs, 10.5)], np.c_[xs, np.full_like(xs, 11.5)]]
    expected = 2 * 2 * np.sqrt(0.75) / a / np.pi
    assert abs(circle.circle_scan_density(positions, length=length, centre_y=11.0, samples=5600) - expected) < 0.01


def test_a_uniform_strip_reads_its_density_and_the_lattice_start_aliases():
    rng = np.random.default_rng(0)
    length = 28.0
    positions = np.c_[rng.uniform(0, length, 200_000), rng.uniform(9.0, 13.0, 200_000)]
    rho = 200_000 / (length * 4.0)
    assert abs(circle.circle_scan_density(positions, length=length, centre_y=11.0) / rho - 1.0) < 0.01
    rows = {r["start"]: r for r in circle.main(["--seeds", "1"])}
    assert rows["lattice"]["scan"] > 1.1  # rho = 1: the crystal's rows against the circle, +15 %
