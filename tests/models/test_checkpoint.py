"""Checkpoints load across train/eval modes; exported nets compute what the escnn nets compute."""

from __future__ import annotations

import pytest
import torch

from epg.models import (
    ModelSettings,
    build_model,
    export_for_inference,
    load_checkpoint,
    load_weights,
    save_checkpoint,
    strip_escnn_buffers,
)


def inputs(kind: str, size: int = 32):
    g = torch.Generator().manual_seed(0)
    if kind == "graspnet":
        return (torch.rand(2, 1, size, size, generator=g),)
    if kind == "criticnet":
        return (torch.rand(2, 4, size, size, generator=g),)
    labels = torch.randint(0, 4, (2, size, size), generator=g)
    return torch.rand(2, 1, size, size, generator=g), (labels == 2).float()[:, None], labels


def outputs(model, args):
    with torch.no_grad():
        return model(*args)


@pytest.mark.parametrize("kind", ["graspnet", "criticnet", "pushnet"])
@pytest.mark.parametrize("saved_in_train_mode", [True, False])
def test_round_trip_across_modes(tmp_path, small_settings, kind, saved_in_train_mode):
    torch.manual_seed(0)
    settings = small_settings(image_size=32)
    model = build_model(kind, settings)
    with torch.no_grad():  # move the weights away from their initial values
        for p in model.parameters():
            p.add_(0.01 * torch.randn_like(p))
    model.train(saved_in_train_mode)
    reference = outputs(model.eval(), inputs(kind))
    model.train(saved_in_train_mode)
    path = save_checkpoint(tmp_path / f"{kind}.pt", model, crop_px=32 if kind == "criticnet" else None)
    assert not any(k.endswith((".filter", ".expanded_bias")) for k in torch.load(path)["state_dict"])

    loaded, loaded_settings = load_checkpoint(path, train=saved_in_train_mode)  # load into the other mode...
    assert loaded_settings == settings and loaded.training == saved_in_train_mode
    torch.testing.assert_close(outputs(loaded.eval(), inputs(kind)), reference)
    loaded_eval, _ = load_checkpoint(path, train=False)
    torch.testing.assert_close(outputs(loaded_eval, inputs(kind)), reference)


def test_load_weights_from_an_eval_mode_state_dict_refreshes_the_eval_filters(small_settings):
    torch.manual_seed(0)
    source = build_model("graspnet", small_settings(image_size=32)).eval()
    eval_state = source.state_dict()
    assert any(k.endswith(".filter") for k in eval_state)  # the trap this guards against
    torch.manual_seed(1)
    target = build_model("graspnet", small_settings(image_size=32)).eval()  # stale filters of other weights
    load_weights(target, eval_state)
    assert not target.training
    torch.testing.assert_close(outputs(target, inputs("graspnet")), outputs(source, inputs("graspnet")))
    train_state = build_model("graspnet", small_settings()).train().state_dict()
    assert strip_escnn_buffers(eval_state).keys() == train_state.keys()


def test_twin_checkpoint_and_mismatch(tmp_path, small_settings):
    twin = build_model("criticnet", small_settings(image_size=32, equivariant=False))
    path = save_checkpoint(tmp_path / "twin.pt", twin, crop_px=32)
    loaded, settings = load_checkpoint(path)
    assert type(loaded).__name__ == "CriticNetCNN" and not settings.equivariant
    torch.testing.assert_close(outputs(loaded, inputs("criticnet")), outputs(twin.eval(), inputs("criticnet")))
    with pytest.raises(ValueError, match="export"):
        save_checkpoint(tmp_path / "x.pt", export_for_inference(twin))


@pytest.mark.parametrize("kind", ["graspnet", "criticnet", "pushnet"])
def test_export_matches_escnn_in_either_mode(small_settings, kind):
    torch.manual_seed(0)
    model = build_model(kind, small_settings(image_size=32))
    exported = export_for_inference(model)  # from train mode
    assert model.training and not exported.training
    assert not any(type(m).__module__.startswith("escnn") for m in exported.modules())
    expected = outputs(model.eval(), inputs(kind))
    torch.testing.assert_close(outputs(exported, inputs(kind)), expected, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(outputs(export_for_inference(model), inputs(kind)), expected, rtol=1e-5, atol=1e-6)


def test_settings_round_trip_through_dict():
    s = ModelSettings(grasp_widths=(4, 8), equivariant=False)
    d = s.to_dict()
    d["grasp_widths"] = list(d["grasp_widths"])  # as YAML/JSON would give it back
    assert ModelSettings.from_dict(d) == s


def test_criticnet_checkpoint_records_its_crop(tmp_path, small_settings):
    """Whoever scores with a CriticNet reads the crop it was trained on from its checkpoint, not from params."""
    from epg.models.checkpoint import critic_crop_px

    critic = build_model("criticnet", small_settings(image_size=32))
    assert critic_crop_px(save_checkpoint(tmp_path / "c.pt", critic, crop_px=24)) == 24
    with pytest.raises(ValueError, match="train_critic.crop_px"):
        save_checkpoint(tmp_path / "no_crop.pt", critic)
    # 0: whole images (the paper profile), recorded as such
    assert critic_crop_px(save_checkpoint(tmp_path / "whole.pt", critic, crop_px=0)) == 0
    legacy = tmp_path / "legacy.pt"  # a checkpoint written before crops were recorded
    payload = torch.load(tmp_path / "c.pt")
    del payload["crop_px"]
    torch.save(payload, legacy)
    with pytest.raises(ValueError, match="legacy.pt.*does not record its crop"):
        critic_crop_px(legacy)
    graspnet = save_checkpoint(tmp_path / "g.pt", build_model("graspnet", small_settings(image_size=32)))
    with pytest.raises(ValueError, match="not a CriticNet"):
        critic_crop_px(graspnet)


def test_a_checkpoint_of_an_older_net_names_its_file(tmp_path, small_settings):
    """Weights that do not fit today's net (e.g. a twin PushNet from before its shared-bias head) give an error that
    names the file and the stage to rerun, not PyTorch's raw missing/unexpected-keys message."""
    twin = build_model("pushnet", small_settings(image_size=32, equivariant=False))
    path = save_checkpoint(tmp_path / "old_twin.pt", twin)
    payload = torch.load(path)
    sd = payload["state_dict"]
    sd["unet2.head.weight"], sd["unet2.head.bias"] = sd.pop("unet2.head.conv.weight"), torch.zeros(18)  # old layout
    torch.save(payload, path)
    with pytest.raises(ValueError, match="old_twin.pt: its weights do not fit today's PushNetCNN"):
        load_checkpoint(path)


@pytest.mark.parametrize("kind", ["graspnet", "criticnet", "pushnet"])
def test_loading_draws_no_initial_weights_and_gives_the_nets_built_with_them(tmp_path, small_settings, kind):
    # load_checkpoint builds the escnn convolutions without their (costly, random) initialisation: the net must be
    # the one a fully initialised build gives once the same weights are loaded, buffers included
    torch.manual_seed(2)
    before_any_load = build_model(kind, small_settings(image_size=32)).state_dict()
    torch.manual_seed(1)
    settings = small_settings(image_size=32)
    path = save_checkpoint(tmp_path / f"{kind}.pt", build_model(kind, settings),
                           crop_px=32 if kind == "criticnet" else None)
    initialised = build_model(kind, settings)
    load_weights(initialised, torch.load(path)["state_dict"])
    loaded, _ = load_checkpoint(path, train=True)
    assert list(loaded.state_dict()) == list(initialised.state_dict())
    assert all(torch.equal(a, b) for a, b in zip(loaded.state_dict().values(), initialised.state_dict().values(),
                                                 strict=True))
    assert torch.equal(outputs(loaded.eval(), inputs(kind)), outputs(initialised.eval(), inputs(kind)))
    # and a net built after a load draws its weights again: the same as the same seed gave before any load
    torch.manual_seed(2)
    after_a_load = build_model(kind, settings).state_dict()
    assert all(torch.equal(before_any_load[k], after_a_load[k]) for k in before_any_load)
