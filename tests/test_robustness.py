import numpy as np
import pytest

from drake_bridge.design.bridge import harmonic_design, lab_design
from drake_bridge.design.robustness import e95, p_stand, perturbed_placements
from drake_bridge.errors import DesignError


def test_harmonic_bridge_survives_about_nine_millimetres():
    # Its margin is 8.56 mm; independent errors rarely all line up against it.
    assert e95(harmonic_design(), samples=200) == pytest.approx(9.0, abs=1.0)


def test_probability_falls_with_the_error():
    design = lab_design()
    probabilities = [p_stand(design, e, samples=60) for e in (2.0, 9.0, 22.0)]
    assert probabilities[0] == 1.0
    assert probabilities[0] >= probabilities[1] >= probabilities[2]
    assert probabilities[2] < 0.5


def test_no_error_means_the_nominal_answer():
    assert p_stand(lab_design(), 0.0, samples=10) == 1.0


def test_overlapping_placements_are_placed_against_each_other():
    design = harmonic_design()
    errors = np.zeros(len(design.placements))
    errors[9] = 3.0  # the second level-5 stick, pushed toward the first (touching at 0)
    placed = perturbed_placements(design, errors)
    assert placed[9].y_mm == pytest.approx(placed[8].y_mm - 75.0)


def test_negative_error_is_refused():
    with pytest.raises(DesignError, match="placement error must be >= 0 mm"):
        p_stand(lab_design(), -1.0)
