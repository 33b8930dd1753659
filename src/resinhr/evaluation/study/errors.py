"""The user study's error family."""

from __future__ import annotations

from resinhr.core.errors import ResinError


class StudyError(ResinError):
    """A user-study input (eval folder, study folder, answer, participant) is wrong or incomplete."""

    status = 400  # the HTTP status the study server answers with
