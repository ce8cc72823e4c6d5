"""The experiments of ``python -m pegtutor reproduce``, one module each (see pegtutor.reproduce)."""
