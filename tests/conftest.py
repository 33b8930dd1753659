"""Shared fixtures: the body model, a verifier context and small motions."""

from __future__ import annotations

import pytest

from resinhr.motion.verifier import VerifyContext
from resinhr.robot.body import NaoBody, default_body


@pytest.fixture(scope="session")
def body() -> NaoBody:
    return default_body()


@pytest.fixture()
def ctx() -> VerifyContext:
    return VerifyContext()


@pytest.fixture(scope="session")
def standinit(body: NaoBody) -> dict[str, float]:
    return body.posture("StandInit")
