"""The pipeline's result: stage entries of the compensation JSON."""

from gaitfix.compensation.stages import Compensation, stage_summary


def test_a_stage_entry_is_its_report_plus_the_models_excursions_in_mm_and_mrad():
    entry = stage_summary({"samples": 3, "zmp_error": {"max_mm": 1.5}}, 0.0384567891, 0.00012345678)
    assert entry == {"samples": 3, "zmp_error": {"max_mm": 1.5}, "pendulum_max_mm": 38.4568, "flywheel_max_mrad": 0.1235}


def test_the_output_is_the_last_stage():
    stages = {"input": {"k": 0}, "ff": {"k": 1}, "fb": {"k": 2}}
    summary = Compensation.summary_of(stages, 3.0, {"ff": "ff3"})
    assert summary == {"stages": stages, "output": {"k": 2}, "padded_s": 3.0, "at_rest": True,
                       "options": {"ff": "ff3"}}
    assert list(summary["stages"]) == ["input", "ff", "fb"]
