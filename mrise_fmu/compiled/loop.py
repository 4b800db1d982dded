"""The closed loop's sampled-data schedule over the kernels, the form numba compiles.

    for n = 0, 1, ...:  t_n = t0 + n h
        command_n = cascade.update(t_n, h, plant outputs at t_n, reference at t_n)
        plant RK4 over [t_n, t_n + h], command_n and the disturbance at t_n held

It is ``mrise_fmu.simulate``'s schedule (described there), which runs it over the objects
the FMUs use, the controller sampled at T_s = h (each step one instant of its grid,
mrise_fmu.sampling: t_k and t_prev are the instants the objects compute); the tests hold
the two equal (``mrise_fmu.compiled.arguments`` runs this one as plain Python,
``mrise_fmu.compiled`` compiled). A run stops at the first t where the plant
leaves its domain (plant.domain_status) or the position error exceeds the bound (status
POSITION_BOUND). Rows go to ``record(sink, i, t, y, ref, command, d)``: in CPython ``sink``
is the table (one row per output interval); compiled code may pass other sinks. ``run`` is
``start`` and ``advance`` over all n steps; a long run calls ``advance`` step range by step
range with the state it returned, a table of one chunk as its sink (``compiled_arguments``).

The law and the signals are arguments, as the functions ``kernels.cascade.update`` takes:
``law_start`` (the law module's INITIAL_STATE), ``law_update``, ``law_rate``, and
``reference(ref_code, t, ref_p)`` and ``disturbance(dist_code, t, dist_p)``, the signal
registry's dispatchers (``mrise_fmu.signals``: a signal by its code, its values in p); the
reference is blended in over ``ramp`` s (0: not). In CPython they are plain functions; the
compiled engine compiles the loop once per law with them as compile-time constants.
"""

from __future__ import annotations

from ..kernels import cascade, plant, references

OK = plant.IN_DOMAIN
POSITION_BOUND = 3  # after plant.NOT_FINITE = 1 and plant.FLIPPED = 2


def record(sink, i: int, t: float, y, ref, command, d) -> None:
    """Row i of the table: time, plant outputs, the rotor outputs (none: the letter's ideal
    actuation), reference, controller outputs, disturbance."""
    sink[i] = (t, *y, 0.0, 0.0, 0.0, 0.0, 0.0, *ref, *command, *d)


def start(t0: float, s, damping, input_gains, nominal, ref_code: int, ref_p, ramp: float,
          dist_code: int, dist_p, law_start, reference, disturbance) -> tuple:
    """The loop's state at t0 from plant state s: (s, y, ref, d, command, outer, inner,
    f_phi, f_theta, t_prev, g1), whose y, ref, command and d are the first row (g1, the
    thrust direction at s, is carried to each step's first RK4 stage)."""
    ref = references.with_ramp(reference(ref_code, t0, ref_p), t0, ramp)
    d = disturbance(dist_code, t0, dist_p)
    command = cascade.initial_output(nominal)
    # The accelerations at t0 for the first held command (QuadrotorDynamics.hold).
    g1 = plant.attitude_column(s[6], s[7], s[8])
    a = plant.accelerations(s[3], s[4], s[5], s[9], s[10], s[11], g1,
                            plant.input_terms(command, d, input_gains), damping)
    y = plant.outputs(s, a)
    return (s, y, ref, d, command, law_start, law_start, cascade.FILTER_STATE,
            cascade.FILTER_STATE, 0.0, g1)


def step(k: int, h: float, t0: float, bound2: float, s, y, ref, d, command, outer, inner,
         f_phi, f_theta, t_prev: float, g1, damping, input_gains, substeps: int, k_outer,
         k_inner, nominal, omega: float, decay: float, derivative: float, ref_code: int,
         ref_p, ramp: float, dist_code: int, dist_p, law_update, law_rate, reference,
         disturbance) -> tuple:
    """Step k (t_k = t0 + k h) of one run from its state (see start): the controller's
    sample at t_k (``control``), the reference and disturbance at t_k + h (``signals``),
    then the plant's motion to t_k + h (``motion``). Returns (status, the state after it);
    a status other than OK ends the run (the state then holds the plant state reached).
    ``advance`` runs it for one run; the batch engine (``compiled.batch``) runs its parts
    for many draws side by side (each half for a block's draws in one loop, the signals,
    the same for all of them, once): the one description of a step."""
    command, outer, inner, f_phi, f_theta = control(
        k, h, t0, y, ref, outer, inner, f_phi, f_theta, t_prev, k_outer, k_inner, nominal,
        omega, decay, derivative, law_update, law_rate)
    ref_next, d_next = signals(k, h, t0, ref_code, ref_p, ramp, dist_code, dist_p, reference,
                               disturbance)
    status, s, y, ref, d, g1 = motion(h, bound2, s, d, ref_next, d_next, command, g1, damping,
                                      input_gains, substeps)
    return status, (s, y, ref, d, command, outer, inner, f_phi, f_theta, t0 + k * h, g1)


def control(k: int, h: float, t0: float, y, ref, outer, inner, f_phi, f_theta,
            t_prev: float, k_outer, k_inner, nominal, omega: float, decay: float,
            derivative: float, law_update, law_rate) -> tuple:
    """The controller's sample at t_k = t0 + k h from the plant outputs ``y`` and the
    reference then: (command, outer, inner, f_phi, f_theta), ``kernels.cascade.update``."""
    return cascade.update(outer, inner, f_phi, f_theta, t_prev, t0 + k * h, h, y, ref,
                          k_outer, k_inner, nominal, omega, decay, derivative, law_update,
                          law_rate)


def signals(k: int, h: float, t0: float, ref_code: int, ref_p, ramp: float, dist_code: int,
            dist_p, reference, disturbance) -> tuple:
    """(reference, disturbance) at t_k + h, the end of step k."""
    # At t_k + h, not t0 + (k + 1) h: the generator FMUs step from t_k by h and evaluate
    # there, and the two differ in the last bit now and then.
    t = (t0 + k * h) + h
    return (references.with_ramp(reference(ref_code, t, ref_p), t, ramp),
            disturbance(dist_code, t, dist_p))


def motion(h: float, bound2: float, s, d, ref_next, d_next, command, g1, damping,
           input_gains, substeps: int) -> tuple:
    """The plant's RK4 over the step with ``command`` and ``d`` held, the domain check, the
    outputs and the position-error check against ``ref_next`` (the reference at the step's
    end): (status, s, y, ref, d, g1) at the step's end, the signals ``ref_next`` and
    ``d_next``."""
    s_next, a, g1_next = plant.rk4_step(s, g1, plant.input_terms(command, d, input_gains),
                                        damping, h, substeps)
    status = plant.domain_status(s_next)
    y = plant.outputs(s_next, a)
    # No early return outside the domain: a run that stopped keeps its plant state only,
    # and a branch-free step is what a loop over many draws vectorises without selects
    # (compiled.batch).
    ex, ey, ez = y[0] - ref_next[0], y[1] - ref_next[1], y[2] - ref_next[2]
    if status == OK and ex * ex + ey * ey + ez * ez > bound2:
        status = POSITION_BOUND
    return status, s_next, y, ref_next, d_next, g1_next


def advance(k0: int, k1: int, every: int, h: float, t0: float, bound2: float, carry,
            damping, input_gains, substeps: int, k_outer, k_inner, nominal, omega: float,
            derivative: float, ref_code: int, ref_p, ramp: float, dist_code: int, dist_p, sink,
            i: int, law_update, law_rate, reference, disturbance) -> tuple:
    """Steps k0 .. k1 - 1 (t_k = t0 + k h) from the loop's state `carry` (see start), each
    recorded row (k + 1 a multiple of every) going to the sink's rows i, i + 1, ...;
    returns (next row, status, time of the last step taken, the state then). A run is
    start, its first row, then advance over any split of 0 .. n: the same arithmetic."""
    decay = cascade.filter_decay(omega, h)
    t = t0 + k0 * h
    to_record = every - k0 % every  # steps to the next row: a countdown, not a division
    for k in range(k0, k1):
        s, y, ref, d, command, outer, inner, f_phi, f_theta, t_prev, g1 = carry
        status, carry = step(k, h, t0, bound2, s, y, ref, d, command, outer, inner, f_phi,
                             f_theta, t_prev, g1, damping, input_gains, substeps, k_outer,
                             k_inner, nominal, omega, decay, derivative, ref_code, ref_p, ramp,
                             dist_code, dist_p, law_update, law_rate, reference, disturbance)
        t = t0 + (k + 1) * h
        if status != OK:
            return i, status, t, carry
        to_record -= 1
        if to_record == 0:
            record(sink, i, t, carry[1], carry[2], carry[4], carry[3])
            i += 1
            to_record = every
    return i, OK, t, carry


def run(n: int, every: int, h: float, t0: float, bound2: float, s, damping, input_gains,
        substeps: int, k_outer, k_inner, nominal, omega: float, derivative: float,
        ref_code: int, ref_p, ramp: float, dist_code: int, dist_p, sink, law_start, law_update,
        law_rate, reference, disturbance) -> tuple:
    """n steps of h from t0 and plant state s; returns (rows recorded, status, time of the
    last step taken, plant state then). ``bound2`` is the squared position-error bound;
    ``derivative`` is cascade.FILTER or cascade.ANALYTIC (phi_d, theta_d's derivatives)."""
    carry = start(t0, s, damping, input_gains, nominal, ref_code, ref_p, ramp, dist_code,
                  dist_p, law_start, reference, disturbance)
    record(sink, 0, t0, carry[1], carry[2], carry[4], carry[3])
    n_rows, status, t, carry = advance(0, n, every, h, t0, bound2, carry, damping, input_gains,
                                       substeps, k_outer, k_inner, nominal, omega,
                                       derivative, ref_code, ref_p, ramp, dist_code, dist_p,
                                       sink, 1, law_update, law_rate, reference, disturbance)
    return n_rows, status, t, carry[0]
