"""The structured joint movement library: authored NAO V6 gestures with phrases, emotions and keyframes."""

from resinhr.motion.library.loader import (
    GESTURE_JOINTS,
    Gesture,
    GestureCheck,
    GestureLibrary,
    bundled_data_dir,
    default_library,
    load_file,
    load_library,
    parse_gesture,
    user_library_dir,
    verify_gestures,
)
from resinhr.motion.library.schema import CATEGORIES, EMOTIONS, GestureSpec, normalize_emotion

__all__ = [
    "CATEGORIES",
    "EMOTIONS",
    "GESTURE_JOINTS",
    "Gesture",
    "GestureCheck",
    "GestureLibrary",
    "GestureSpec",
    "bundled_data_dir",
    "default_library",
    "load_file",
    "load_library",
    "normalize_emotion",
    "parse_gesture",
    "user_library_dir",
    "verify_gestures",
]
