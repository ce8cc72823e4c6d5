"""The checkers of notebook 03 accept the right answers and reject wrong ones."""

from __future__ import annotations

import numpy as np

from pegtutor.demo import load_truth, shipped_demo
from pegtutor.exercises import check, registry
from pegtutor.exercises.nb03 import LOOPY, PIXEL
from pegtutor.scene import default_scene


def verdict(key, answer):
    return registry()[key].checker(answer)[0]


def test_min_pairs():
    assert verdict("03.min-pairs", 4)
    assert not verdict("03.min-pairs", 3) and not verdict("03.min-pairs", 8)


def test_pixel_to_cell_against_a_hand_computation():
    # the orthographic demo camera: 320 px across 1.1 m, the workspace starts 5 cm in
    s = 320 / 1.1
    x, y = (PIXEL[0] / s) - 0.05, 1.0 - PIXEL[1] / s
    right = (int(x / 0.05), int(y / 0.05))
    assert right == tuple(default_scene().to_cell(np.array([x, y]), 20))
    assert verdict("03.pixel-to-cell", right)
    assert verdict("03.pixel-to-cell", np.array(right))
    assert not verdict("03.pixel-to-cell", right[::-1])
    assert not verdict("03.pixel-to-cell", (right[0] + 1, right[1]))


def test_init_box():
    truth = load_truth(shipped_demo("poor"))
    assert verdict("03.init-box", truth["init_box"])
    u, v = truth["pixels"][0]
    assert verdict("03.init-box", (u - 9, v - 9, 18, 18))
    assert not verdict("03.init-box", (u + 20, v, 15, 15))  # beside the block
    assert not verdict("03.init-box", (0, 0, 300, 280))  # the whole frame


def test_cut_loop():
    assert verdict("03.cut-loop", [(2, 7), (2, 6), (3, 6), (3, 7)])
    assert not verdict("03.cut-loop", LOOPY)
    assert not verdict("03.cut-loop", [(2, 7), (2, 6), (3, 6)])


def test_check_prints_and_never_raises(capsys):
    assert not check("03.cut-loop", "not cells")
    assert "wrong form" in capsys.readouterr().out
    assert not check("03.min-pairs", None)
