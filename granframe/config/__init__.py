"""Run configuration: one TOML file that describes a run completely (SI units: m, s, kg, rad).

:mod:`~granframe.config.schema` holds the attrs tables, :mod:`~granframe.config.toml` reads and
writes them (one-line :class:`ConfigError` naming the key path on bad input), and
:mod:`~granframe.config.reference` generates the reference page. Building and running a config
is :mod:`granframe.workflow`.
"""

from .reference import reference_markdown, write_reference
from .schema import (OUTPUT_FIELDS, ConfigError, InitialConfig, OutputConfig, ParticlesConfig, RunConfig,
                     RunControl)
from .toml import (OLD_STRATEGY_KEYS, STRATEGY_KEY, load_config, parse_toml, registered_name, to_dict, to_toml,
                   with_overrides)

__all__ = ["OLD_STRATEGY_KEYS", "OUTPUT_FIELDS", "STRATEGY_KEY", "ConfigError", "InitialConfig", "OutputConfig",
           "ParticlesConfig", "RunConfig", "RunControl", "load_config", "parse_toml", "reference_markdown",
           "registered_name", "to_dict", "to_toml", "with_overrides", "write_reference"]
