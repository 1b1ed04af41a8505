"""PushNet and its graph block: exact 180-degree and node-level equivariance, 60-degree bounds, ragged batches."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from epg.action_space import rotate_image
from epg.models import PushNet, PushNetCNN, build_pushnet, export_for_inference
from epg.models.graph_attention import object_masks, target_graph, target_index

LOOSE_60 = 0.35  # measured 0.15 here (0.06-0.25 over scenes, from mask edges); wrong shift 0.96, perturbed 1.4


@pytest.fixture(scope="module")
def net(small_settings):
    torch.manual_seed(0)
    return PushNet(small_settings()).eval()


@pytest.fixture(scope="module")
def batch(tools):
    """Two 48 px scenes with 5 and 3 objects; the target is the object with the largest id."""
    rng = np.random.default_rng(0)
    scenes = [tools.make_scene(rng, 48, n) for n in (5, 3)]
    height = np.stack([h for h, _ in scenes])[:, None]
    labels = np.stack([lab for _, lab in scenes])
    target = np.stack([lab == lab.max() for lab in labels]).astype(np.float32)[:, None]
    return height, target, labels


def run(model, height, target, labels, target_id=None) -> np.ndarray:
    args = [torch.from_numpy(np.ascontiguousarray(a)) for a in (height, target, labels)]
    with torch.no_grad():
        return model(*args, target_id=target_id).numpy()


def rotated(batch, angle):
    height, target, labels = batch
    nearest = dict(interpolation=cv2.INTER_NEAREST)
    return rotate_image(height, angle), rotate_image(target, angle, **nearest), rotate_image(labels, angle, **nearest)


def test_graph_connects_target_to_near_objects_only():
    labels = torch.zeros(1, 32, 32, dtype=torch.long)
    labels[0, 10:14, 10:14] = 1  # target, centroid (11.5, 11.5)
    labels[0, 10:14, 20:24] = 2  # 10 px away
    labels[0, 28:32, 28:32] = 3  # 24 px away
    masks = object_masks(labels, n_objects=4)  # id 4 is absent
    target = target_index(masks, (labels == 1).float()[:, None])
    assert target.tolist() == [0]
    adj = target_graph(masks, masks.sum(dim=(-2, -1)), target, threshold_px=15.0)[0]
    expected = torch.tensor([[1, 1, 0, 0], [1, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0]], dtype=torch.bool)
    assert torch.equal(adj, expected)
    assert target_index(masks, torch.zeros(1, 1, 32, 32)).tolist() == [-1]


def test_graph_attention_is_exactly_equivariant_for_every_c6_element(net):
    """Node vectors carry the regular representation: permuting each field's 6 channels cyclically by any
    element of C6 (including 60 degrees, which the pixel grid cannot represent) permutes the layer's output."""
    torch.manual_seed(1)
    nodes = torch.randn(2, 4, net.attention.query.module.in_type.size)
    adj = torch.rand(2, 4, 4) > 0.4
    adj |= torch.eye(4, dtype=torch.bool)

    def act(v, r):
        return v.reshape(*v.shape[:-1], -1, 6).roll(r, dims=-1).reshape(v.shape)

    with torch.no_grad():
        out = net.attention(nodes, adj)
        for r in range(1, 6):
            torch.testing.assert_close(net.attention(act(nodes, r), adj), act(out, r), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("size", [16, 40])
def test_shapes(net, small_settings, size):
    labels = np.zeros((2, size, size), np.int64)
    labels[0, :4, :4], labels[1, -4:, -4:] = 1, 2
    zeros = np.zeros((2, 1, size, size), np.float32)
    assert run(net, zeros, zeros, labels).shape == (2, 18, size, size)
    twin = PushNetCNN(small_settings()).eval()
    assert run(twin, zeros, zeros, labels).shape == (2, 18, size, size)
    assert run(net, zeros, zeros, np.zeros_like(labels)).shape == (2, 18, size, size)  # no objects at all


def test_factory(small_settings):
    assert isinstance(build_pushnet(small_settings()), PushNet)
    assert isinstance(build_pushnet(small_settings(equivariant=False)), PushNetCNN)


def test_batch_with_different_object_counts_equals_single_runs(net, batch):
    height, target, labels = batch
    assert labels[0].max() != labels[1].max()
    together = run(net, height, target, labels)
    for i in range(2):
        alone = run(net, height[i : i + 1], target[i : i + 1], labels[i : i + 1])
        np.testing.assert_allclose(together[i : i + 1], alone, rtol=1e-4, atol=1e-6)


def test_explicit_target_id_equals_derived_target(net, batch):
    height, target, labels = batch
    ids = torch.tensor([labels[0].max(), labels[1].max()])
    np.testing.assert_allclose(run(net, *batch, target_id=ids), run(net, *batch), rtol=1e-6, atol=1e-7)
    other = run(net, *batch, target_id=torch.tensor([1, 1]))
    assert np.abs(other - run(net, *batch)).max() > 1e-6  # the graph depends on which node is the target


def test_exact_equivariance_180(net, batch, tools):
    space = tools.action_space(48)
    y, y_rot = run(net, *batch), run(net, *rotated(batch, 180))
    assert tools.max_relative_error(y_rot, space.rotate_push_map(y, 180)) < 1e-4


def test_equivariance_60_is_approximate_and_shifts_channels_by_plus_3(net, batch, tools):
    space, inner = tools.action_space(48), tools.disk(48, 0.3)
    exported = export_for_inference(net)
    y, y_rot = run(exported, *batch), run(exported, *rotated(batch, 60))
    assert tools.relative_error(y_rot, space.rotate_push_map(y, 60), inner) < LOOSE_60
    wrong = np.roll(rotate_image(y, 60), -3, axis=-3)
    assert tools.relative_error(y_rot, wrong, inner) > LOOSE_60
    tools.perturb_plain_convs(exported, 0.5)  # control: broken weight sharing must fail the same bound
    y, y_rot = run(exported, *batch), run(exported, *rotated(batch, 60))
    assert tools.relative_error(y_rot, space.rotate_push_map(y, 60), inner) > LOOSE_60


def test_export_matches_escnn(net, batch):
    exported = export_for_inference(net)
    assert not any("escnn" in type(m).__module__ for m in exported.modules())
    np.testing.assert_allclose(run(exported, *batch), run(net, *batch), rtol=1e-5, atol=1e-6)


def test_twin_pushnet_cannot_keep_a_free_constant_per_push_direction(small_settings):
    """The twin's head shares one bias over its 18 push directions (escnn ties the C6 net's over each field's six
    rotations: 3 biases): with one bias per direction, Huber regression on one chosen direction per sample fitted
    a constant per direction and the default run's twin ignored the scene (it pushed one way on 12 of 12 probe
    targets). A structural test: the net can still make constant features into per-direction offsets through its
    weights; whether the twin learns is measured by train_push's push-gain check and ``epg.bench.push_maps``."""
    torch.manual_seed(0)
    twin = PushNetCNN(small_settings())
    head = twin.unet2.head
    biases = [p for name, p in head.named_parameters() if name.endswith("bias")]
    assert [b.numel() for b in biases] == [1]
    with torch.no_grad():
        head.bias.fill_(0.37)
        out = head(torch.zeros(1, head.conv.in_channels, 5, 5))  # no features: only the bias is left
    assert out.shape[1] == 18
    torch.testing.assert_close(out, torch.full_like(out, 0.37))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_twin_pushnet_starts_out_depending_on_the_scene_more_than_on_the_direction(small_settings, tools, seed):
    """At initialisation the twin's Q varies more over the image within a push direction than between the
    directions' means, as the C6 net's does: with PyTorch's default init (random biases everywhere) a constant per
    direction dominated (0.0019 within against 0.023 between on a default-width test scene), which the bandit then
    fitted instead of the scene (``epg.models.twins.he_init_``)."""
    rng = np.random.default_rng(seed)
    height, labels = tools.make_scene(rng, 48, 5)
    target = (labels == labels.max()).astype(np.float32)
    torch.manual_seed(seed)
    q = run(PushNetCNN(small_settings()).eval(), height[None, None], target[None, None], labels[None])[0]
    within, between = q.std(axis=(1, 2)).mean(), q.mean(axis=(1, 2)).std()
    assert within > between, (within, between)
