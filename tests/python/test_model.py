"""gladius.load: Q, V and pi against what `gladius q` prints for the same checkpoint, the
definitions of V and pi, shapes and refusals."""

import csv
import subprocess

import numpy as np
import pytest

import gladius


def gladius_q(cli, checkpoint, obs, replica, tmp_path):
    """`gladius q` for `obs`: its q, v and pi columns."""
    obs_file = tmp_path / "obs.csv"
    np.savetxt(obs_file, obs, delimiter=",", fmt="%.9g")
    out = subprocess.run(
        [cli, "q", "--checkpoint", str(checkpoint), "--obs", str(obs_file),
         "--replica", str(replica)],
        check=True, capture_output=True, text=True,
    ).stdout
    rows = list(csv.DictReader(out.splitlines()))
    actions = sum(1 for k in rows[0] if k.startswith("q"))
    q = np.array([[float(r[f"q{a}"]) for a in range(actions)] for r in rows])
    v = np.array([float(r["v"]) for r in rows])
    pi = np.array([[float(r[f"pi{a}"]) for a in range(actions)] for r in rows])
    return q, v, pi


def observations(n, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(n, 4)) * [1.0, 1.5, 0.15, 1.5]).astype(np.float32)


@pytest.mark.parametrize("replica", [0, 1])
def test_q_v_pi_are_what_gladius_q_prints(trained_run, gladius_cli, tmp_path, replica):
    model = gladius.load(trained_run.dir)
    obs = observations(64, seed=replica)
    q, v, pi = gladius_q(gladius_cli, trained_run.dir, obs, replica, tmp_path)
    # `gladius q` prints 7 significant digits.
    np.testing.assert_allclose(model.q(obs, replica), q, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(model.value(obs, replica), v, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(model.policy(obs, replica), pi, rtol=1e-6, atol=1e-7)
    # The two replicas are different networks.
    other = model.q(obs, 1 - replica)
    assert np.max(np.abs(other - q)) > 1e-3


def test_value_and_policy_are_the_soft_max_of_q(trained_run):
    model = trained_run.load()
    obs = observations(100)
    for replica, lam in enumerate(model.lambdas):
        q = model.q(obs, replica).astype(np.float64)
        v = lam * np.log(np.sum(np.exp(q / lam), axis=1))
        pi = np.exp((q - v[:, None]) / lam)
        np.testing.assert_allclose(model.value(obs, replica), v, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(model.policy(obs, replica), pi, rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(model.act(obs, replica), np.argmax(q, axis=1))


def test_shapes_and_input_types(trained_run):
    model = trained_run.load()
    obs = observations(5)
    assert model.q(obs).shape == (5, 2) and model.q(obs).dtype == np.float32
    assert model.value(obs).shape == (5,)
    assert model.policy(obs).shape == (5, 2)
    np.testing.assert_array_equal(model.q(obs[2]), model.q(obs)[2])
    assert model.value(obs[2]).shape == ()
    # float64, lists and strided views are converted, with the same numbers.
    np.testing.assert_array_equal(model.q(obs.astype(np.float64)), model.q(obs))
    np.testing.assert_array_equal(model.q(obs.tolist()), model.q(obs))
    wide = np.zeros((5, 8), dtype=np.float32)
    wide[:, ::2] = obs
    np.testing.assert_array_equal(model.q(wide[:, ::2]), model.q(obs))
    assert model.q(np.zeros((0, 4), dtype=np.float32)).shape == (0, 2)
    # Rows are independent: a large batch gives each row's own numbers.
    many = observations(10_000, seed=3)
    np.testing.assert_array_equal(model.q(many)[[0, 4095, 4096, 9999]],
                                  model.q(many[[0, 4095, 4096, 9999]]))


def test_properties(trained_run):
    model = gladius.load(trained_run.checkpoint)
    assert model.file == str(trained_run.checkpoint)
    assert model.algo == "off-gladius"
    assert (model.obs_dim, model.num_actions, model.hidden) == (4, 2, [64, 64])
    assert model.network_names == ["q", "xi"]
    assert model.lambdas == [1.0, 1.0]
    layers = model.layers(1)
    assert [w.shape for w, _ in layers] == [(64, 4), (64, 64), (2, 64)]
    assert [b.shape for _, b in layers] == [(64,), (64,), (2,)]
    assert [w.shape for w, _ in model.layers(0, "xi")] == [(64, 4), (64, 64), (2, 64)]
    assert "iteration 400" in repr(model)


def test_refusals(trained_run, tmp_path):
    model = trained_run.load()
    with pytest.raises(ValueError, match="takes 4 values per observation"):
        model.q(np.zeros((3, 5), dtype=np.float32))
    with pytest.raises(ValueError, match=r"shape \(obs_dim,\) or \(N, obs_dim\)"):
        model.q(np.zeros((2, 3, 4), dtype=np.float32))
    with pytest.raises(IndexError, match="replica 2 is out of range.*replicas 0..1"):
        model.q(observations(1), replica=2)
    with pytest.raises(IndexError, match="replica -1"):
        model.layers(-1)
    with pytest.raises(ValueError, match="no network 'nu'"):
        model.layers(0, "nu")
    bad = tmp_path / "bad.gckpt"
    bad.write_bytes(b"GLADCKPT not really")
    with pytest.raises(RuntimeError, match="bad.gckpt"):
        gladius.load(bad)
    with pytest.raises(RuntimeError, match="checkpoint"):
        gladius.load(tmp_path)  # a folder without checkpoints


def behaviour_logits(model, obs, replica=0):
    """The stored behaviour network's logits, by numpy from its layers (ReLU between them)."""
    x = np.asarray(obs, dtype=np.float64)
    layers = model.layers(replica, network="behavior")
    for i, (w, b) in enumerate(layers):
        x = x @ w.T.astype(np.float64) + b
        if i < len(layers) - 1:
            x = np.maximum(x, 0.0)
    return x


def test_act_keeps_to_the_actions_the_behaviour_filter_admits(cartpole, trained_run, tmp_path):
    run = gladius.train(
        cartpole.dataset, backend="cpu", seeds=1, out=tmp_path / "filtered", force=True,
        iters=300, support_filter=0.5, hidden=[64, 64], batch=256, log_every=100, verbose=False,
    )
    model = run.load()
    assert model.support_filters == [0.5]
    assert "behavior" in model.network_names
    obs = observations(300)
    q = model.q(obs).astype(np.float64)
    z = behaviour_logits(model, obs)
    for tau in (0.5, 0.9):
        admitted = z >= z.max(axis=1, keepdims=True) + np.log(tau)
        expected = np.where(admitted, q, -np.inf).argmax(axis=1)
        got = model.act(obs, support_filter=tau)
        # A row whose two logits lie within float32 rounding of the threshold may go either way.
        margin = np.abs(z - (z.max(axis=1, keepdims=True) + np.log(tau))).min(axis=1)
        clear = margin > 1e-4
        np.testing.assert_array_equal(got[clear], expected[clear])
    np.testing.assert_array_equal(model.act(obs), model.act(obs, support_filter=0.5))
    np.testing.assert_array_equal(model.act(obs, support_filter=0), np.argmax(q, axis=1))
    assert model.act(obs[3]) == model.act(obs)[3]
    with pytest.raises(ValueError, match="support_filter"):
        model.act(obs, support_filter=1.5)
    # A run trained without the filter has no behaviour network to filter with.
    with pytest.raises(ValueError, match="behaviour network"):
        trained_run.load().act(obs, support_filter=0.5)


def test_layer_norm_runs_in_q_and_is_refused_as_plain_layers(cartpole, tmp_path):
    run = gladius.train(
        cartpole.dataset, backend="cpu", seeds=1, out=tmp_path / "normed", force=True,
        iters=100, layer_norm=True, verbose=False, hidden=[16, 16], batch=64, log_every=50,
    )
    model = run.load()
    obs = observations(20)
    q = model.q(obs)
    assert q.shape == (20, 2) and np.all(np.isfinite(q))
    np.testing.assert_array_equal(model.act(obs), np.argmax(q, axis=1))
    with pytest.raises(ValueError, match="layer norm"):
        model.layers()
    with pytest.raises(ValueError, match="layer norm"):
        model.layers(0, "xi")
