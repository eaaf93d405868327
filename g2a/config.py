"""Load and validate a g2a config (YAML) against the JSON schema shipped in the package."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from g2a.data.spec import DatasetSpec, dataset_from_config
from g2a.errors import ConfigError

SCHEMA_PATH = Path(__file__).resolve().parent / "schemas" / "config.schema.json"
DEFAULT_CONFIG = Path("config/config.yaml")


@functools.cache
def schema() -> dict[str, Any]:
    """The config's JSON schema."""
    return json.loads(SCHEMA_PATH.read_text())


def validate(config: dict[str, Any], source: str | Path = "config") -> dict[str, Any]:
    """Raise ConfigError naming the first offending key, else return the config with defaults filled."""
    validator = jsonschema.Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        error = min(errors, key=lambda e: len(e.absolute_path) == 0)
        key = ".".join(str(p) for p in error.absolute_path) or "(top level)"
        raise ConfigError(f"invalid config key {key}: {error.message}", path=source,
                          fix="correct that key (the schema is g2a/schemas/config.schema.json)")
    config.setdefault("results", "results")
    config.setdefault("device", "auto")
    return config


def load_config(path: str | Path = DEFAULT_CONFIG) -> dict[str, Any]:
    """Read and validate a YAML config file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("config file not found", path=path, fix="pass --config PATH (default: config/config.yaml)")
    try:
        config = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"not valid YAML ({error})", path=path) from None
    if not isinstance(config, dict):
        raise ConfigError("the config must be a mapping", path=path)
    return validate(config, path)


def dataset_spec(config: dict[str, Any], name: str, base_dir: str | Path = ".") -> DatasetSpec:
    """The DatasetSpec of data set `name` in a validated config."""
    datasets = config["datasets"]
    if name not in datasets:
        raise ConfigError(
            f"no data set {name!r} in the config (known: {', '.join(sorted(datasets))})",
            fix="add it under `datasets:` or pick a known one",
        )
    return dataset_from_config(name, datasets[name], base_dir=base_dir)
