"""CTRNN (eq. 1) against hand-computed values and a NumPy reference."""
import jax
import numpy as np
import pytest

from sbotlab.engine import ctrnn

# The step compiled as the engine runs it (inside a program): called op by op, each of its operations
# would be compiled as a program of its own, for each shape.
step = jax.jit(ctrnn.step)


def reference_step(p, y, inputs, dt=0.2):
    """Eq. (1) with forward Euler, written plainly in float64 NumPy."""
    w_in, w_rec, w_out, tau, bias, out_bias = (np.asarray(a, np.float64) for a in p)
    z = lambda x: 1.0 / (1.0 + np.exp(-x))
    dydt = np.empty(10)
    for i in range(10):
        total = -y[i]
        for j in range(11):
            total += w_in[j, i] * inputs[j]
        for k in range(10):
            total += w_rec[k, i] * z(y[k] + bias[k])
        dydt[i] = total / tau[i]
    y_next = y + dt * dydt
    o = np.array([sum(w_out[j, i] * z(y_next[j] + bias[j]) for j in range(10)) + out_bias[i] for i in range(3)])
    return y_next, z(o)


def zero_params(**fields):
    base = dict(
        w_in=np.zeros((11, 10)), w_rec=np.zeros((10, 10)), w_out=np.zeros((10, 3)),
        tau=np.full(10, 0.2), bias=np.zeros(10), out_bias=np.zeros(3),
    )
    base.update(fields)
    return ctrnn.Params(**{k: np.asarray(v, np.float32) for k, v in base.items()})


def test_genotype_length_and_layout():
    assert ctrnn.GENOTYPE_LENGTH == 263 == 110 + 100 + 30 + 10 + 10 + 3
    g = np.arange(263, dtype=np.float32) / 100.0 - 1.0  # every gene distinct, within [-10, 10]
    p = ctrnn.decode(g)
    assert p.w_in.shape == (11, 10) and p.w_rec.shape == (10, 10) and p.w_out.shape == (10, 3)
    assert p.tau.shape == (10,) and p.bias.shape == (10,) and p.out_bias.shape == (3,)
    # w[j, i] is the weight from j to i, genes in row-major order per block.
    assert float(p.w_in[2, 3]) == pytest.approx(g[2 * 10 + 3])
    assert float(p.w_rec[4, 7]) == pytest.approx(g[110 + 4 * 10 + 7])
    assert float(p.w_out[9, 2]) == pytest.approx(g[210 + 9 * 3 + 2])
    assert float(p.bias[5]) == pytest.approx(g[250 + 5])
    assert float(p.out_bias[1]) == pytest.approx(g[261])


def test_gene_to_tau_mapping():
    tau = np.asarray(ctrnn.gene_to_tau(np.array([-10.0, 0.0, 10.0, -20.0, 20.0], np.float32)))
    np.testing.assert_allclose(tau, [0.2, 2.0, 20.0, 0.2, 20.0], rtol=1e-6)
    assert np.all(tau >= ctrnn.DT)  # Euler leak dt / tau <= 1


def test_encode_inverts_decode():
    g = np.random.default_rng(3).uniform(-10, 10, 263).astype(np.float32)
    np.testing.assert_allclose(ctrnn.encode(ctrnn.decode(g)), g, atol=1e-4)
    with pytest.raises(ValueError, match="w_in"):
        ctrnn.encode(zero_params()._replace(w_in=np.zeros((10, 10))))


def test_batch_decode_puts_batch_last():
    g = np.random.default_rng(0).uniform(-10, 10, (5, 263)).astype(np.float32)
    p = ctrnn.decode(g)
    assert p.w_in.shape == (11, 10, 5) and p.tau.shape == (10, 5) and p.out_bias.shape == (3, 5)
    one = ctrnn.decode(g[3])
    for a, b in zip(p, one):
        np.testing.assert_array_equal(np.asarray(a)[..., 3], np.asarray(b))


def _kernels_lowered(fn):
    """How many programs JAX lowers (compiled now or read from the compilation cache) while fn() runs."""
    import jax.monitoring

    events = []
    listener = lambda event, duration, **_: events.append(event)  # noqa: E731
    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        fn()
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    return events.count("/jax/core/compile/jaxpr_to_mlir_module_duration")


def test_a_concrete_genotype_is_cut_up_without_a_kernel_per_slice():
    # A new batch size compiles gene_to_tau's few kernels, not one per slice and reshape of the layout
    # (a process decodes genotype batches of many sizes: populations, selection pools, single controllers).
    tau_alone = _kernels_lowered(lambda: ctrnn.gene_to_tau(np.zeros((10, 29), np.float32)))
    assert tau_alone > 0  # the count sees compilations
    assert _kernels_lowered(lambda: ctrnn.decode(np.zeros((31, ctrnn.GENOTYPE_LENGTH), np.float32))) <= tau_alone
    # Under a trace, decode slices in JAX, with the same genes in the same places.
    g = np.random.default_rng(5).uniform(-10, 10, (4, ctrnn.GENOTYPE_LENGTH)).astype(np.float32)
    traced, concrete = jax.jit(ctrnn.decode)(g), ctrnn.decode(g)
    for name in ctrnn.Params._fields:
        if name != "tau":  # the one computed part, which XLA may fuse differently inside a larger program
            np.testing.assert_array_equal(np.asarray(getattr(traced, name)), np.asarray(getattr(concrete, name)))


def test_hand_computed_single_synapse():
    # One synapse GA -> neuron 1 of weight 2, tau = 0.2 s: y1 = 0 + 0.2 * (2 * 1) / 0.2 = 2.
    w_in = np.zeros((11, 10))
    w_in[0, 0] = 2.0
    w_out = np.zeros((10, 3))
    w_out[0, 2] = 1.0
    p = zero_params(w_in=w_in, w_out=w_out, out_bias=[0.0, 3.0, 0.0])
    inputs = np.zeros(11, np.float32)
    inputs[0] = 1.0
    y, out = step(p, np.zeros(10, np.float32), inputs)
    expected_y = np.zeros(10)
    expected_y[0] = 2.0
    np.testing.assert_allclose(np.asarray(y), expected_y, atol=1e-6)
    z = lambda x: 1 / (1 + np.exp(-x))
    # Hidden firing Z(y + bias): Z(2) for neuron 1, Z(0) = 0.5 for the others.
    np.testing.assert_allclose(np.asarray(out), [0.5, z(3.0), z(z(2.0))], rtol=1e-6)


def test_hand_computed_leak_and_recurrence():
    # tau = 2 s: y_next = y + 0.2 / 2 * (-y + w_rec[k, i] Z(y_k + b_k)).
    w_rec = np.zeros((10, 10))
    w_rec[1, 0] = -4.0
    p = zero_params(w_rec=w_rec, tau=np.full(10, 2.0), bias=np.full(10, 1.0))
    y0 = np.zeros(10, np.float32)
    y0[0], y0[1] = 3.0, -1.0
    y, _ = step(p, y0, np.zeros(11, np.float32))
    z0 = 1 / (1 + np.exp(-0.0))  # neuron 2's firing Z(-1 + 1)
    expected = y0 + 0.1 * (-y0)
    expected[0] = 3.0 + 0.1 * (-3.0 - 4.0 * z0)
    np.testing.assert_allclose(np.asarray(y), expected, rtol=1e-6)


def test_matches_numpy_reference_over_steps():
    rng = np.random.default_rng(11)
    for _ in range(5):
        g = rng.uniform(-10, 10, 263).astype(np.float32)
        p = ctrnn.decode(g)
        y = np.zeros(10)
        yj = np.zeros(10, np.float32)
        for _ in range(20):
            inputs = rng.uniform(0, 1, 11)
            y, out = reference_step(p, y, inputs)
            yj, outj = step(p, yj, inputs.astype(np.float32))
            np.testing.assert_allclose(np.asarray(yj), y, rtol=2e-4, atol=2e-4)
            np.testing.assert_allclose(np.asarray(outj), out, rtol=1e-4, atol=1e-5)


def test_robot_axis_broadcasts_against_params():
    g = np.random.default_rng(5).uniform(-10, 10, 263).astype(np.float32)
    p = ctrnn.decode(g)
    inputs = np.random.default_rng(6).uniform(0, 1, (2, 11)).astype(np.float32)
    y2, out2 = step(p, np.zeros((2, 10), np.float32), inputs)
    for r in range(2):
        y1, out1 = step(p, np.zeros(10, np.float32), inputs[r])
        np.testing.assert_allclose(np.asarray(y2[r]), np.asarray(y1), rtol=1e-6)
        np.testing.assert_allclose(np.asarray(out2[r]), np.asarray(out1), rtol=1e-6)


def test_target_major_weights_and_carried_firing_are_bitwise_the_plain_step():
    # The engine's loop form (weights target-major, firing rates carried) must
    # not change a bit of any trial; a batch of networks, both robots, 30 steps.
    rng = np.random.default_rng(9)
    p = ctrnn.decode(rng.uniform(-10, 10, (64, 263)).astype(np.float32))
    tm = ctrnn.target_major(p)
    assert tm.w_in.shape == (10, 11, 64) and tm.w_out.shape == (3, 10, 64)
    np.testing.assert_array_equal(np.asarray(tm.w_rec), np.swapaxes(np.asarray(p.w_rec), 0, 1))
    plain = jax.jit(lambda y, x: ctrnn.step(p, y, x))
    carried = jax.jit(lambda y, x, f: ctrnn.step(tm, y, x, ctrnn.DT, f))
    y_a = y_b = np.zeros((2, 10, 64), np.float32)
    f_b = ctrnn.firing(tm, y_b)
    for _ in range(30):
        inputs = rng.uniform(0, 1, (2, 11, 64)).astype(np.float32)
        y_a, out_a = plain(y_a, inputs)
        y_b, out_b, f_b = carried(y_b, inputs, f_b)
        np.testing.assert_array_equal(np.asarray(y_a), np.asarray(y_b))
        np.testing.assert_array_equal(np.asarray(out_a), np.asarray(out_b))
        np.testing.assert_array_equal(np.asarray(f_b), np.asarray(ctrnn.firing(p, y_a)))


def test_sigmoid_values():
    np.testing.assert_allclose(np.asarray(ctrnn.sigmoid(np.array([0.0, 2.0, -2.0], np.float32))),
                               [0.5, 1 / (1 + np.exp(-2)), 1 / (1 + np.exp(2))], rtol=1e-6)


@pytest.mark.parametrize(
    "genotype, message",
    [
        (np.zeros(262), "263 genes"),
        (np.zeros((2, 264)), "263 genes"),
        (np.zeros((2, 2, 263)), "263 genes"),
        (np.r_[np.zeros(262), np.nan], "non-finite"),
        (np.r_[np.inf, np.zeros(262)], "non-finite"),
    ],
)
def test_validate_genotypes_rejects(genotype, message):
    with pytest.raises(ValueError, match=message):
        ctrnn.validate_genotypes(genotype)
