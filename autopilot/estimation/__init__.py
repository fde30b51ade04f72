"""Onboard state estimation: the error-state EKF (error_state_ekf.py, its kernel ekf_kernel.py,
its parameters estimator_params.py; derivation in docs/estimator.md)."""
