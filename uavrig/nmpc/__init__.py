"""Nonlinear MPC on the analytic model: the OCP and its solvers, the EKF, the compiled-artifact cache."""
