"""Exceptions shared by every layer; their messages are written for users."""


class SolverError(RuntimeError):
    """A solver cannot go on (diverged, failed to converge); the message says where and when."""
