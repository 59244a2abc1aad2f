"""Observables of a run, as pure functions of states, arrays and time series (SI units).

* :mod:`.spatial` — distance to the nearest wall (d_average), its fluctuation, clustering index;
* :mod:`.structure` — clusters at contact, pair correlation g(r), local area fraction (through freud);
* :mod:`.phases` — numbers of slipping, rolling and moving spheres;
* :mod:`.temperature` — granular temperature, near the walls and away from them;
* :mod:`.energy` — translational, rotational and total kinetic energy, dissipation rate;
* :mod:`.speeds` — fluctuation-speed distributions and their fits;
* :mod:`.fields` — coarse-grained velocity fields;
* :mod:`.timeseries` — an observer that records all of these at exact sampling times, and
  statistics over seeds;
* :mod:`.plots` — snapshots, quiver plots and mean ± spread bands.
"""

from .energy import dissipation_rate, energy_components, normalized
from .fields import velocity_field
from .phases import phase_counts
from .spatial import dispersion_index, uniform_wall_distance, wall_distance_stats, wall_distances
from .speeds import (
    MODELS,
    FitResult,
    fit_speed_distribution,
    fluctuation_speeds,
    maxwell_boltzmann_shape_test,
    maxwell_boltzmann_test,
    speed_histogram,
)
from .structure import cluster_labels, cluster_sizes, local_area_fraction, mean_cluster_size, radial_distribution
from .temperature import granular_temperature, temperature_by_wall_distance
from .timeseries import Recorder, sampling_times, seed_statistics

__all__ = [
    "MODELS",
    "FitResult",
    "Recorder",
    "cluster_labels",
    "cluster_sizes",
    "dispersion_index",
    "dissipation_rate",
    "energy_components",
    "fit_speed_distribution",
    "fluctuation_speeds",
    "granular_temperature",
    "local_area_fraction",
    "maxwell_boltzmann_shape_test",
    "maxwell_boltzmann_test",
    "mean_cluster_size",
    "normalized",
    "phase_counts",
    "radial_distribution",
    "sampling_times",
    "seed_statistics",
    "speed_histogram",
    "temperature_by_wall_distance",
    "uniform_wall_distance",
    "velocity_field",
    "wall_distance_stats",
    "wall_distances",
]
