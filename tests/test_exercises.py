"""The exercise machinery, and the checkers of notebook 00 with right and wrong answers."""

import numpy as np
import pytest

from pegtutor.exercises import check, exercise, is_correct, registry
from pegtutor.scene import default_scene


def test_registry_loads_every_notebook_module():
    keys = registry()
    assert "00.hole-cells" in keys and "00.start-target-distance" in keys
    assert all(k[:2].isdigit() and k[2] == "." for k in keys)


def test_check_says_right_wrong_and_unanswered(capsys):
    s = default_scene()
    distance = float(np.hypot(0.7 - 0.2, 0.225 - 0.75))  # by hand
    check("00.start-target-distance", distance)
    assert "Correct" in capsys.readouterr().out
    check("00.start-target-distance", distance + 0.01)
    out = capsys.readouterr().out
    assert "Not yet" in out and "Hint: scene.start_xy" in out
    check("00.start-target-distance", None)
    assert "Not answered" in capsys.readouterr().out
    check("00.start-target-distance", "far")
    assert "wrong form" in capsys.readouterr().out
    assert is_correct("00.start-target-distance", distance)
    assert not is_correct("00.start-target-distance", None)
    # the hole is 0.12 m wide; 20 x 20 cells of 0.05 m: centres 0.625..0.775 -> 0.675, 0.725
    assert s.hole_width == 0.12
    assert is_correct("00.hole-cells", 2)
    assert not is_correct("00.hole-cells", 3)
    assert not is_correct("00.hole-cells", 2.5)


def test_unknown_key_and_duplicate_registration():
    with pytest.raises(KeyError, match="no exercise"):
        check("99.nothing", 1)
    with pytest.raises(ValueError, match="twice"):
        exercise("00.hole-cells")(lambda a: True)
