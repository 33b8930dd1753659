"""Example motions shipped with resinhr (Choregraphe exports and motion JSON)."""

from importlib import resources
from pathlib import Path


def example_path(name: str) -> Path:
    """Path of a bundled example file, e.g. ``wave_hello_bezier.py``."""
    return Path(str(resources.files("resinhr.motion.examples").joinpath(name)))


EXAMPLES = ("wave_hello_bezier.py", "wave_hello.json", "open_arms_simplified.py", "infeasible.json")
