"""Measuring: progress lines, the one-thread guard, paired timing."""
