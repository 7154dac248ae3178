"""Fixtures shared by several test files."""

from wheel_env import wheel_env

__all__ = ["wheel_env"]
