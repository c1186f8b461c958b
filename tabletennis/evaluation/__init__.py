"""Evaluation: measuring what the assembled system does, from the world's records and ports.

calibration.py   the world's impact coefficients from its own impact records, and the small worlds
                 (arm free or held) that measure them
"""
