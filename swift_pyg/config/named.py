"""The configurations shipped inside the package, by name: one per dataset (``swift_pyg/configs/<source>.yaml``,
named as :data:`swift_pyg.data.DATASETS` names the dataset) and one per model or ablation
(``swift_pyg/configs/models/<name>.yaml``), layered in order as files are (``--config sim --config lstm``)."""

from __future__ import annotations

import difflib
from pathlib import Path

from .resolve import ConfigError

#: The folder of the shipped configurations.
CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
#: The folder of the shipped model configurations (the model files the experiments' cells name).
MODELS_DIR = CONFIG_DIR / "models"


def named_configs() -> dict[str, Path]:
    """Name -> file of every shipped configuration, the datasets' first."""
    return {p.stem: p for p in [*sorted(CONFIG_DIR.glob("*.yaml")), *sorted(MODELS_DIR.glob("*.yaml"))]}


def config_file(spec: str | Path) -> Path:
    """The file ``spec`` names: a path (a :class:`~pathlib.Path`, or text with a folder or a ``.yaml`` / ``.yml``
    suffix) as it is, else the shipped configuration of that name."""
    text = str(spec)
    if isinstance(spec, Path) or "/" in text or "\\" in text or text.endswith((".yaml", ".yml")):
        return Path(spec)
    names = named_configs()
    if text not in names:
        close = difflib.get_close_matches(text, list(names), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"config {text!r} is neither a file (a path, or a name ending in .yaml) nor a shipped configuration"
            f"{hint}; shipped: {', '.join(names)}"
        )
    return names[text]
