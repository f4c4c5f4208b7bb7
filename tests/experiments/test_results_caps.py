"""A run's results.md sets its scores beside the paper's with both step caps, and says so."""

from qexplore.experiments.paper import PAPER_STEP_CAP
from qexplore.experiments.report import write_results


def test_results_name_both_step_caps_and_say_when_they_differ(short_run_copy):
    results, _ = write_results(short_run_copy, video_steps=3)
    text = results.read_text()
    assert "| | step cap | final test score | best test score |" in text
    assert "| this run | 20 | " in text  # the run's eval.max_steps
    assert f"| paper (Fig. 6) | {PAPER_STEP_CAP} | -20: 30 steps, then the end wall |" in text
    assert (
        "This run's evaluation episodes stop after 20 steps, the paper's after 1000: a "
        "score here is at most 20."
    ) in text
