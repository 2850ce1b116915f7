"""Receding-horizon convex MPC with an exact, cached QP solver."""
