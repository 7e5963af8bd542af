"""The trained network in PyTorch: tensors in and out through DLPack, and state_dict() loading
into torch.nn.Sequential(Linear, ReLU, Linear, ReLU, Linear) with the same Q values."""

import numpy as np
import pytest

torch = pytest.importorskip(
    "torch", reason="torch is not installed: the DLPack and state_dict tests need it"
)

import gladius  # noqa: E402,F401  (import errors surface here, before the fixtures use it)


def as_numpy(tensor):
    return np.from_dlpack(tensor.detach().cpu().contiguous())


def test_cpu_tensors_in_tensors_out(trained_run):
    model = trained_run.load()
    x = torch.randn(7, 4, generator=torch.Generator().manual_seed(0))
    q = model.q(x, 1)
    assert isinstance(q, torch.Tensor) and q.dtype == torch.float32 and q.shape == (7, 2)
    np.testing.assert_array_equal(as_numpy(q), model.q(as_numpy(x), 1))
    np.testing.assert_array_equal(as_numpy(model.value(x)), model.value(as_numpy(x)))
    np.testing.assert_array_equal(as_numpy(model.policy(x)), model.policy(as_numpy(x)))
    # One observation; a tensor that requires grad; float64; a non-contiguous view.
    assert model.q(x[3]).shape == (2,)
    np.testing.assert_array_equal(as_numpy(model.q(x.clone().requires_grad_())), as_numpy(model.q(x)))
    np.testing.assert_array_equal(as_numpy(model.q(x.double())), as_numpy(model.q(x)))
    wide = torch.zeros(7, 8)
    wide[:, ::2] = x
    np.testing.assert_array_equal(as_numpy(model.q(wide[:, ::2])), as_numpy(model.q(x)))


def test_state_dict_loads_into_a_sequential_with_the_same_q(trained_run):
    model = trained_run.load()
    obs = torch.randn(256, 4, generator=torch.Generator().manual_seed(1))
    for replica in range(model.replicas):
        state = model.state_dict(replica)
        assert list(state) == ["0.weight", "0.bias", "2.weight", "2.bias", "4.weight", "4.bias"]
        assert tuple(state["0.weight"].shape) == (64, 4)
        assert tuple(state["4.weight"].shape) == (2, 64)
        net = torch.nn.Sequential(
            torch.nn.Linear(4, 64), torch.nn.ReLU(),
            torch.nn.Linear(64, 64), torch.nn.ReLU(),
            torch.nn.Linear(64, 2),
        )
        net.load_state_dict(state)  # strict: every key and shape
        with torch.no_grad():
            q_torch = as_numpy(net(obs))
        q = model.q(as_numpy(obs), replica)
        # float32 products summed in another order.
        np.testing.assert_allclose(q_torch, q, rtol=1e-5, atol=1e-5)
        assert np.max(np.abs(q)) > 0.1  # a trained network, not zeros
        with torch.no_grad():
            np.testing.assert_allclose(as_numpy(model.to_torch(replica)(obs)), q,
                                       rtol=1e-5, atol=1e-5)


def test_state_dict_of_another_network(trained_run):
    model = trained_run.load()
    xi = model.state_dict(0, network="xi")
    q = model.state_dict(0)
    assert list(xi) == list(q)
    assert not torch.equal(xi["0.weight"], q["0.weight"])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device for torch here")
def test_cuda_tensors_come_back_on_their_device(trained_run):
    model = trained_run.load()
    x = torch.randn(5, 4, device="cuda")
    q = model.q(x)
    assert q.device == x.device
    np.testing.assert_array_equal(as_numpy(q), model.q(as_numpy(x)))
