"""The intrinsic motivation system: regions, memory-based experts, learning progress (IAC)."""

from curiobot.services.motivation.learner import Learner, LearnerFileError, Observation

__all__ = ["Learner", "LearnerFileError", "Observation"]
