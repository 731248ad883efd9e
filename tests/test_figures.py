"""The build's pictures explain themselves: captions with the outcome, a legend, a scale."""

from types import SimpleNamespace

import numpy as np

from drake_bridge.design import get_design
from drake_bridge.task.figures import caption_camera, caption_final, outcome_words


def outcome(levels, stands=True):
    return SimpleNamespace(levels=levels, stands=stands, span_mm=240.84, sticks_placed=11,
                           sticks_total=11)


def test_the_outcome_is_said_in_words_with_one_level_singular():
    assert outcome_words(outcome(1)) == "stands, 1 level, span 240.8 mm, 11 of 11 sticks placed"
    assert outcome_words(outcome(6, False)).startswith("does not stand, 6 levels")


def test_captions_add_a_band_with_text_and_a_50_mm_scale_bar():
    image = np.full((450, 800, 3), 128, np.uint8)
    final = caption_final(image, get_design("lab"), outcome(6), px_per_mm=1.6)
    assert final.shape[1] == 800 and final.shape[0] > 450
    band = final[450:]
    assert (band[:, :400] < 50).any()                   # text on the left
    bar_row = band[18, 600:]                            # the bar, right of the text
    dark = np.flatnonzero(bar_row[:, 0] < 50)
    assert abs((dark.max() - dark.min() + 1) - 80) <= 2     # 50 mm at 1.6 px/mm
    assert (final[:450] == image).all()                 # the picture itself untouched
    camera = caption_camera(np.full((480, 640, 3), 200, np.uint8), "robust", 11)
    assert camera.shape[0] == 480 + 3 * 22 + 12
