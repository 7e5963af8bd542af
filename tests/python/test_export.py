"""`gladius export` writes a trained network that safetensors, onnxruntime and numpy load and
run outside gladius, computing the Q values `gladius q` prints.

The gladius driver is found as tests/python/cli_runner.py says.
"""

import io

import numpy as np
import pytest

from cli_runner import gladius

HIDDEN = "16,8"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A two-replica run on a tabular dataset and observations to evaluate on."""
    root = tmp_path_factory.mktemp("export")
    data = root / "data"
    gladius("tabular", "--out", data, "--episodes", 200)
    run = root / "run"
    gladius("train", "--dataset", data, "--out", run, "--iters", 60, "--log-every", 20,
            "--hidden", HIDDEN, "--batch", 64, "--seeds", 2, "--lambda", "0.5")
    # The one-hot states, and random observations that drive every ReLU both ways.
    rng = np.random.default_rng(5)
    obs = np.vstack([np.eye(6, dtype=np.float32), rng.normal(0, 2, (40, 6)).astype(np.float32)])
    obs_file = root / "obs.csv"
    np.savetxt(obs_file, obs, delimiter=",", fmt="%.9g")
    return run, obs_file, np.loadtxt(obs_file, delimiter=",", dtype=np.float32)


def q_of_gladius(run, obs_file, replica):
    out = gladius("q", "--checkpoint", run, "--obs", obs_file, "--replica", replica).stdout
    table = np.genfromtxt(io.StringIO(out), delimiter=",", names=True)
    actions = sorted(n for n in table.dtype.names if n.startswith("q"))
    return np.column_stack([table[n] for n in actions])


def sequential_forward(tensors, obs):
    """nn.Sequential(Linear, ReLU, ..., Linear) over the exported tensors, in float32."""
    layers = sorted({int(name.split(".")[0]) for name in tensors})
    assert layers == list(range(0, 2 * len(layers), 2)), "Linear modules at even indices"
    h = obs
    for i, layer in enumerate(layers):
        w, b = tensors[f"{layer}.weight"], tensors[f"{layer}.bias"]
        assert w.dtype == np.float32 and b.dtype == np.float32
        assert w.shape == (b.shape[0], h.shape[1]), "weight [out, in]"
        h = h @ w.T + b
        if i + 1 < len(layers):
            h = np.maximum(h, 0)
    return h


def export(run, fmt, out, *extra):
    gladius("export", "--checkpoint", run, "--format", fmt, "--out", out, *extra)
    return out


@pytest.mark.parametrize("replica", [0, 1])
def test_safetensors(trained, tmp_path, replica):
    from safetensors import safe_open
    from safetensors.numpy import load_file

    run, obs_file, obs = trained
    path = export(run, "safetensors", tmp_path / "q.safetensors", "--replica", replica)
    tensors = load_file(str(path))
    assert sorted(tensors) == ["0.bias", "0.weight", "2.bias", "2.weight", "4.bias", "4.weight"]
    assert tensors["0.weight"].shape == (16, 6)
    np.testing.assert_allclose(sequential_forward(tensors, obs), q_of_gladius(run, obs_file, replica),
                               rtol=1e-5, atol=1e-5)
    with safe_open(str(path), "np") as f:
        meta = f.metadata()
    assert meta["replica"] == str(replica)
    assert meta["network"] == "q"
    assert meta["lambda"] == "0.5"
    assert meta["spec"] == "6-16-8-3"


@pytest.mark.parametrize("replica", [0, 1])
def test_npz(trained, tmp_path, replica):
    run, obs_file, obs = trained
    path = export(run, "npz", tmp_path / "q.npz", "--replica", replica)
    with np.load(path) as archive:
        tensors = {name: archive[name] for name in archive.files}
    assert sorted(tensors) == ["0.bias", "0.weight", "2.bias", "2.weight", "4.bias", "4.weight"]
    np.testing.assert_allclose(sequential_forward(tensors, obs), q_of_gladius(run, obs_file, replica),
                               rtol=1e-5, atol=1e-5)
    import zipfile

    with zipfile.ZipFile(path) as z:
        assert z.testzip() is None  # every member's CRC-32 checks


@pytest.mark.parametrize("replica", [0, 1])
def test_onnx(trained, tmp_path, replica):
    import onnx
    import onnxruntime

    run, obs_file, obs = trained
    path = export(run, "onnx", tmp_path / "q.onnx", "--replica", replica)
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    assert model.opset_import[0].version == 13
    assert {p.key: p.value for p in model.metadata_props}["replica"] == str(replica)
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs"]
    assert [o.name for o in session.get_outputs()] == ["q"]
    (q,) = session.run(None, {"obs": obs})
    np.testing.assert_allclose(q, q_of_gladius(run, obs_file, replica), rtol=1e-5, atol=1e-5)
    # Any batch size: the batch dimension is symbolic.
    (one,) = session.run(None, {"obs": obs[:1]})
    np.testing.assert_allclose(one, q[:1], rtol=1e-6, atol=1e-6)


def test_the_formats_agree_on_the_xi_network(trained, tmp_path):
    import onnxruntime
    from safetensors.numpy import load_file

    run, _, obs = trained
    st = load_file(str(export(run, "safetensors", tmp_path / "xi.safetensors", "--network", "xi")))
    with np.load(export(run, "npz", tmp_path / "xi.npz", "--network", "xi")) as archive:
        npz = {name: archive[name] for name in archive.files}
    onnx_path = export(run, "onnx", tmp_path / "xi.onnx", "--network", "xi")
    (xi,) = onnxruntime.InferenceSession(str(onnx_path),
                                         providers=["CPUExecutionProvider"]).run(None, {"obs": obs})
    for name in st:
        np.testing.assert_array_equal(st[name], npz[name])
    np.testing.assert_allclose(sequential_forward(st, obs), xi, rtol=1e-5, atol=1e-5)


def test_refusals_leave_no_file(trained, tmp_path):
    run, _, _ = trained
    out = tmp_path / "q.onnx"
    for args, needle in [
        (["--format", "tflite"], "--format tflite"),
        (["--format", "onnx", "--replica", "2"], "--replica 2"),
        (["--format", "onnx", "--network", "policy"], "--network policy"),
    ]:
        result = gladius("export", "--checkpoint", run, "--out", out, *args, check=False)
        assert result.returncode != 0
        assert needle in result.stderr
        assert result.stderr.count("\n") == 1
        assert not out.exists()
    missing = gladius("export", "--checkpoint", tmp_path / "none.gckpt", "--format", "npz",
                      "--out", out, check=False)
    assert missing.returncode != 0 and "none.gckpt" in missing.stderr
    out.write_bytes(b"keep")
    again = gladius("export", "--checkpoint", run, "--format", "onnx", "--out", out, check=False)
    assert again.returncode != 0 and "--force" in again.stderr
    assert out.read_bytes() == b"keep"
    export(run, "onnx", out, "--force")
    assert out.read_bytes() != b"keep"
    assert [p.name for p in tmp_path.iterdir()] == ["q.onnx"]
