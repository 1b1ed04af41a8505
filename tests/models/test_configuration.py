"""ModelSettings validation and the twins' parameter budget."""

from __future__ import annotations

import pytest

from epg.models import ModelSettings, build_criticnet, build_graspnet, build_pushnet


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("group_order", 5),
        ("group_order", 4),  # divides 36 but not the 18 push orientations
        ("n_grasp_orientations", 17),
        ("kernel_size", 4),
        ("grasp_widths", ()),
        ("critic_widths", (8, 0)),
        ("critic_blocks", 0),
        ("unet_convs_per_level", 0),
        ("push_graph_fields", 0),
        ("graph_edge_threshold_px", -1.0),
        ("image_size", 100),  # not a multiple of 8 (three poolings)
    ],
)
def test_validate_names_the_bad_field(field, value):
    with pytest.raises(ValueError, match=field if field != "group_order" or value == 5 else "n_push_orientations"):
        ModelSettings(**{field: value}).validate()


def test_defaults_are_valid():
    s = ModelSettings().validate()
    assert s.group_order == 6 and s.equivariant and s.image_size % s.spatial_divisor == 0


def test_from_dict_rejects_unknown_fields():
    with pytest.raises(ValueError, match="unknown"):
        ModelSettings.from_dict({"widths": (1, 2)})


def n_params(model) -> int:
    return sum(p.numel() for p in model.parameters())


@pytest.mark.parametrize("build", [build_graspnet, build_criticnet, build_pushnet])
def test_twins_have_a_comparable_parameter_count(small_settings, build):
    equivariant = n_params(build(small_settings()))
    twin = n_params(build(small_settings(equivariant=False)))
    assert 0.8 < twin / equivariant < 1.25
