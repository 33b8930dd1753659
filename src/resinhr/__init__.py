"""resinhr: emotion-aware, speech-synchronized co-speech gestures for NAO V6 (ReSIn-HR)."""

__version__ = "0.1.0"
