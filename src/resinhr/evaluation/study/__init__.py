"""The user-study kit: blinded clips (`build`), the rating form (`server`), the statistics (`analyze`).

A study folder (files.py) is built from an evaluation folder's turns, served to participants who
rate each clip on Gesture Appropriateness, Emotion Compatibility and Overall Naturalness (7-point
Likert scales, as in the ReSIn-HR paper), and analysed into the paper's Table II.
"""

from resinhr.evaluation.study.analyze import Rating, StudyAnalysis, analyze_ratings, analyze_study, holm
from resinhr.evaluation.study.build import BuildResult, build_study
from resinhr.evaluation.study.design import (
    CONFIGURATIONS,
    CRITERIA,
    parse_configurations,
    participant_order,
    williams_square,
)
from resinhr.evaluation.study.errors import StudyError
from resinhr.evaluation.study.files import StudyDir
from resinhr.evaluation.study.store import AnswerStore

__all__ = [
    "CONFIGURATIONS",
    "CRITERIA",
    "AnswerStore",
    "BuildResult",
    "Rating",
    "StudyAnalysis",
    "StudyDir",
    "StudyError",
    "analyze_ratings",
    "analyze_study",
    "build_study",
    "holm",
    "parse_configurations",
    "participant_order",
    "williams_square",
]
