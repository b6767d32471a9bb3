"""The compensation's Options: validated where they are made, the keywords of gaitfix.compensate mapped onto them."""

import numpy as np
import pytest

import gaitfix
from gaitfix.compensation.options import FB_PASSES, FF_VARIANTS, PATTERN_MODELS, Options
from gaitfix.compensation.windows import compensate_windows
from gaitfix.errors import InputError


def test_the_defaults_are_the_papers_pipeline():
    options = Options()
    assert (options.ff, options.fb, options.refine, options.knee, options.pattern_model) == ("ff3", True, False,
                                                                                             True, None)
    assert options.loop_passes() == [("ff", "ff3")] + [("fb", "ff3")] * FB_PASSES
    assert Options(ff="off", fb=False).loop_passes() == []
    assert options.summary(knee=True) == {"knee": True, "ff": "ff3", "fb": True, "refine": False}


@pytest.mark.parametrize("knee, expected", [(True, Options()), (False, Options(knee=False)),
                                            ("off", Options(knee=False)),
                                            *((model, Options(pattern_model=model)) for model in PATTERN_MODELS)])
def test_the_keywords_of_compensate_make_the_options(knee, expected):
    assert Options.of(knee=knee) == expected


def test_a_bad_value_is_an_input_error_naming_the_valid_ones():
    with pytest.raises(InputError, match=r"--ff 'ff4' is not a variant; valid: " + ", ".join(FF_VARIANTS)):
        Options(ff="ff4")
    with pytest.raises(InputError, match=r"pattern model 'cart' is not one; valid: auto, telescopic, whole-body"):
        Options.of(knee="cart")
    with pytest.raises(InputError, match=r"option fb = 'on' is not one; valid: True, False"):
        Options(fb="on")


def test_options_are_a_value():
    with pytest.raises(AttributeError):
        Options().ff = "ff1"
    assert hash(Options(ff="ff2")) == hash(Options(ff="ff2"))


def test_compensate_takes_the_value_or_the_keywords(biped130, walk_pattern):
    head = walk_pattern.head(300)
    by_value = gaitfix.compensate(head, biped130, gaitfix.Options(ff="ff2", knee=False))
    by_keyword = gaitfix.compensate(head, biped130, ff="ff2", knee=False)
    np.testing.assert_array_equal(by_value.pattern.zmp, by_keyword.pattern.zmp)
    assert by_value.summary() == by_keyword.summary()
    assert by_value.options == {"knee": False, "ff": "ff2", "fb": True, "refine": False}


def test_windows_refuse_refine(biped130, walk_pattern):
    with pytest.raises(InputError, match="refine is not causal"):
        compensate_windows(walk_pattern, biped130, lambda rows, dynamics: None, Options(refine=True))


def test_the_cli_variants_are_the_loops_types():
    """options.FF_VARIANTS (light, for the command line) names the loop's variant types, and "off"."""
    from gaitfix.compensation.loop.variants import VARIANTS
    from gaitfix.compensation.options import FF_VARIANTS

    assert FF_VARIANTS == (*VARIANTS, "off")
