"""The right-hand side the integration tests use (imported by test modules in tests/)."""


def rhs_function(model):
    """``f(t, x, inputs, theta_dot, n2) -> (x_dot, omega_dot)`` of ``model``: the compiled
    core where it is available (equal to the reference flexfmu.dynamics.eom to 1e-12,
    tests/native/test_native_rhs.py, and 100x faster), else the reference itself."""
    from flexfmu import native
    from flexfmu.dynamics.eom import derivative

    if native.available():
        return native.Core(model).derivative
    return lambda t, x, u, thd, n2: derivative(model, t, x, u, thd, n2)
