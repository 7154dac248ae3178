"""The navigation layer's error: ``NavigationError`` (an ``AtlantisError``), raised by the Rust
kernels with a stable ``code`` and by the Python side for inputs it refuses."""

from atlantis._core import NavigationError

__all__ = ["NavigationError", "refusal"]


def refusal(message: str, code: str) -> NavigationError:
    """A :class:`NavigationError` with its stable ``code``, as the kernels raise them."""
    err = NavigationError(message)
    err.code = code
    return err
