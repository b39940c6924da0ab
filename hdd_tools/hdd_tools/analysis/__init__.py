"""Servo analysis without middleware: closed-loop covariances, frequency-response estimation from recorded
signals, PES spectra and their cumulative 3 sigma."""
