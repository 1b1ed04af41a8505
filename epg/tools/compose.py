"""Write params.yaml from the Hydra config in pipeline/conf, as `dvc exp run -S ...` does.

    python -m epg.tools.compose                      # the default composition (what is committed)
    python -m epg.tools.compose profile=smoke        # then plain `dvc repro` runs the smoke size
    python -m epg.tools.compose profile=paper train_grasp.epochs=3

Overrides use Hydra's grammar, like `-S`; the profile is chosen first and every other override applies after it.
"""

from __future__ import annotations

import sys
from pathlib import Path

CONF_DIR = Path(__file__).resolve().parents[2] / "pipeline" / "conf"  # the Hydra config that DVC composes


def compose(overrides: list[str]) -> str:
    """The composed settings as YAML text."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = hydra_compose(config_name="config", overrides=overrides)
    OmegaConf.resolve(cfg)
    return OmegaConf.to_yaml(cfg)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    out = Path("params.yaml")
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return
    out.write_text(compose(argv), encoding="utf-8")
    print(f"[compose] wrote {out} ({' '.join(argv) or 'default'})")


if __name__ == "__main__":
    main()
