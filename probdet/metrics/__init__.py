"""Scores of the paper: R, P, F (eq. 15) for detection; E1, E2 (eqs. 13, 14) for partners."""
