"""pegtutor: the companion package of a course on learning to put a block into a hole."""

__version__ = "0.1.0"
