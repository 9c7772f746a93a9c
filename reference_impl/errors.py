"""Errors raised by the reference implementation."""


class URDFError(ValueError):
    """A robot description that cannot be loaded.

    The message always names the file and the element (link or joint) at fault,
    so that a user can fix the description without reading a traceback.
    """
