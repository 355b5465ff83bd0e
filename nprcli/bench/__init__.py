"""Accuracy-versus-time sweeps of every accuracy knob (``npr bench accuracy``)."""
