import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import nnx

from model import MODELS, build_model, point_count
from shapes import InputError

GRID_MODELS = [name for name, model in MODELS.items() if model.inputs == "grids"]


def _count(module) -> int:
    return sum(p.size for p in jax.tree.leaves(nnx.state(module, nnx.Param)))


def test_the_thesis_net_has_the_hand_counted_parameters():
    conv = [5**3 * 1 * 10 + 10, 5**3 * 10 * 30 + 30, 3**3 * 30 * 40 + 40]
    dense = [5**3 * 40 * 180 + 180, 180 * 4 + 4]  # 30 -> pool 3 -> 10 -> pool 2 -> 5
    model = build_model({"name": "thesis"}, grid=30, num_classes=4, rngs=nnx.Rngs(0))
    assert _count(model) == sum(conv) + sum(dense) == 972_134


@pytest.mark.slow
@pytest.mark.parametrize("name", GRID_MODELS)
def test_every_model_maps_grids_to_logits_and_learns(name):
    rngs = nnx.Rngs(params=0, dropout=1)
    model = build_model({"name": name}, grid=30, num_classes=4, rngs=rngs)
    voxels = jnp.asarray(np.random.default_rng(0).random((4, 30, 30, 30)) < 0.05, jnp.uint8)
    model.eval()
    # Jitted as training runs them (op by op, a ResNet's forward and backward take twice as long).
    logits = nnx.jit(lambda m: m(voxels))(model)
    assert logits.shape == (4, 4) and jnp.isfinite(logits).all()
    model.train()
    grads = nnx.jit(nnx.grad(lambda m: m(voxels).sum()))(model)
    norms = [float(jnp.abs(g).sum()) for g in jax.tree.leaves(grads)]
    assert all(np.isfinite(norms)) and sum(n > 0 for n in norms) > len(norms) // 2


@pytest.mark.slow
@pytest.mark.parametrize("name", GRID_MODELS)
def test_logits_are_the_last_dense_layer_of_the_features(name):
    model = build_model({"name": name}, grid=30, num_classes=5, rngs=nnx.Rngs(0))
    model.eval()
    voxels = jnp.asarray(np.random.default_rng(1).random((3, 30, 30, 30)) < 0.05, jnp.uint8)
    features = model.features(voxels)
    assert features.shape == (3, model.logits.in_features)
    assert np.array_equal(model(voxels), model.logits(features))


@pytest.mark.slow
@pytest.mark.parametrize("grid", [16, 32])
def test_models_adapt_to_the_grid_size(grid):
    for name in GRID_MODELS:
        model = build_model({"name": name}, grid=grid, num_classes=4, rngs=nnx.Rngs(0))
        model.eval()
        assert model(jnp.zeros((2, grid, grid, grid))).shape == (2, 4)


def test_the_registry_names_bad_models():
    with pytest.raises(InputError, match="unknown model 'dgcnn'"):
        build_model({"name": "dgcnn"}, grid=30, num_classes=4, rngs=nnx.Rngs(0))
    with pytest.raises(InputError, match=r"model pointnet: points=0 must be an integer >= 1"):
        build_model({"name": "pointnet", "points": 0}, grid=30, num_classes=4, rngs=nnx.Rngs(0))
    with pytest.raises(InputError, match=r"model pointnet: points='many' must be an integer"):
        point_count({"name": "pointnet", "points": "many"})
    with pytest.raises(InputError, match=r"model thesis: .*unexpected keyword argument 'depth'"):
        build_model({"name": "thesis", "depth": 3}, grid=30, num_classes=4, rngs=nnx.Rngs(0))
    with pytest.raises(InputError, match=r"model thesis: .*one more entry than pools"):
        build_model({"name": "thesis", "pools": [3]}, grid=30, num_classes=4, rngs=nnx.Rngs(0))


@pytest.mark.parametrize(("params", "message"), [
    ({"name": "thesis", "channels": [10, "abc", 40]},
     r"^model thesis: channels=\[10, 'abc', 40\] must be integers >= 1$"),
    ({"name": "thesis", "dense": -5}, r"^model thesis: dense=-5 must be an integer >= 1$"),
    ({"name": "thesis", "kernels": 5}, r"^model thesis: kernels=5 must be a list$"),
    ({"name": "resnet", "dropout": 1.0},
     r"^model resnet: dropout=1.0 must be a number in \[0, 1\)$"),
    ({"name": "voxnet", "dropout": [0.2, True, 0.4]},
     r"^model voxnet: dropout=\[0.2, True, 0.4\] must be numbers in \[0, 1\)$"),
    ({"name": "pointnet", "head": [512, 0]}, r"^model pointnet: head=\[512, 0\] must be integers"),
])
def test_a_bad_hyper_parameter_is_named_before_the_model_is_built(params, message):
    with pytest.raises(InputError, match=message):
        build_model(params, grid=30, num_classes=4, rngs=nnx.Rngs(0))


def _point_sets(count: int, points: int = 256) -> jnp.ndarray:
    return jnp.asarray(np.random.default_rng(2).uniform(-1, 1, (count, points, 3)), jnp.float32)


def _pointnet(**params):
    return build_model({"name": "pointnet", "points": 256, **params}, grid=30, num_classes=5,
                       rngs=nnx.Rngs(params=0, dropout=1))


def test_the_registry_builds_pointnet_and_says_it_reads_points():
    assert point_count({"name": "pointnet"}) == 1024  # the class's default
    assert point_count({"name": "pointnet", "points": 256}) == 256
    assert point_count({"name": "thesis"}) is None
    model = _pointnet(shared=[16, 32], head=[24])
    model.eval()
    sets = _point_sets(3)
    features = model.features(sets)
    assert features.shape == (3, 24) and model(sets).shape == (3, 5)
    assert np.array_equal(model(sets), model.logits(features))
    with pytest.raises(ValueError, match=r"takes \(batch, 256, 3\) point sets"):
        model(jnp.zeros((2, 30, 30, 30)))


def test_pointnet_logits_do_not_depend_on_the_points_order():
    model = _pointnet(shared=[16, 32, 64], head=[32])
    model.eval()
    sets = _point_sets(4)
    order = np.random.default_rng(3).permutation(sets.shape[1])
    np.testing.assert_allclose(model(sets[:, order]), model(sets), rtol=1e-5, atol=1e-6)
    # but they do depend on where the points are
    assert not np.allclose(model(sets * jnp.array([1, 1, 0.2])), model(sets))


def test_pointnet_learns_from_every_layer():
    model = _pointnet(shared=[16, 32], head=[24])
    model.train()
    grads = nnx.grad(lambda m: m(_point_sets(4)).sum())(model)
    norms = [float(jnp.abs(g).sum()) for g in jax.tree.leaves(grads)]
    assert all(np.isfinite(norms)) and sum(n > 0 for n in norms) > len(norms) // 2
