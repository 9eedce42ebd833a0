"""Type stubs of senloc's Python package."""

import os
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

__version__: str

class InputError(ValueError):
    """Bad input: the message names the table, row and column."""

    table: Optional[str]
    row: Optional[int]
    column: Optional[str]
    errors: List[Tuple[Optional[int], Optional[str], str]]

class SenlocWarning(UserWarning): ...

Table = Union["pd.DataFrame", Any, Mapping[str, Any]]
"""A pandas DataFrame, a pyarrow Table or a dict of numpy arrays / lists."""

SENSOR_COLUMNS: List[str]
FIX_COLUMNS: List[str]

class Results:
    """The results of a run (see docs/python.md)."""

    document: Dict[str, Any]
    sensors: pd.DataFrame
    run: Dict[str, Any]
    warnings: List[str]
    time_epoch: Optional[str]
    origin: Optional[Dict[str, Any]]
    wind: Optional[Dict[str, Any]]
    unattributed_bad_rows: int
    covariance: np.ndarray
    full_covariance: np.ndarray
    """(n, k, k): each sensor's covariance of `covariance_parameters` (NaN without one)."""
    covariance_parameters: List[str]
    covariance_units: List[str]
    residuals: Optional[pd.DataFrame]
    rejects: Optional[pd.DataFrame]
    def __init__(
        self,
        columns: Mapping[str, Any],
        meta: Mapping[str, Any],
        document: Any = ...,
        residuals_csv: str = ...,
        rejects_csv: str = ...,
        full_covariance: Optional[Tuple[np.ndarray, Sequence[str], Sequence[str]]] = ...,
    ) -> None: ...
    @property
    def document(self) -> Dict[str, Any]:
        """The CLI's JSON document, made when first asked for."""
    def __len__(self) -> int: ...
    def _repr_html_(self) -> str: ...
    def to_json(self) -> str:
        """The CLI's JSON document."""
    def plot(self, ax: Any = ..., track: Optional[Table] = ...) -> Any:
        """Draw the sensors and their 95% ellipses with matplotlib."""

def locate(
    reports: Table,
    track: Union[Table, Sequence[Table], Mapping[str, Table]],
    *,
    method: str = "ml",
    bias: Union[str, float] = "estimate",
    trust_bias: bool = False,
    bias_prior: Optional[Tuple[float, float]] = None,
    sigma: Optional[float] = None,
    k1: Optional[float] = None,
    loss: str = "l2",
    bins: Optional[int] = None,
    noise_model: str = "constant",
    residuals: bool = False,
    passes: int = 5,
    increment: int = 4,
    sound_speed: Union[None, float, str] = None,
    temperature: Optional[float] = None,
    origin: Optional[Tuple[float, float]] = None,
    ground_alt: Optional[float] = None,
    time_offset: float = 0.0,
    time_epoch: Optional[str] = None,
    time_zone: Optional[str] = None,
    max_gap: Optional[float] = None,
    skip_bad_rows: bool = False,
    estimate: Union[None, str, Sequence[str]] = None,
    wind: Optional[Tuple[float, float]] = None,
    track_sigma: Union[None, float, str] = None,
    sensor_height: Optional[float] = None,
    settings: Union[None, str, Mapping[str, Any]] = None,
) -> Results:
    """Locate every sensor of the reports from the track(s); see docs/python.md."""

class Simulated(NamedTuple):
    reports: pd.DataFrame
    track: pd.DataFrame
    truth: pd.DataFrame

def simulate(scenario: Union[str, "os.PathLike[str]", Mapping[str, Any]], seed: Optional[int] = None) -> Simulated:
    """Simulate a scenario as `senloc simulate` does: (reports, track, truth)."""

def crlb(
    reports: Table,
    track: Union[Table, Sequence[Table], Mapping[str, Table]],
    truth: Union[Table, str, "os.PathLike[str]"],
    *,
    sigma: float,
    bias_known: bool = False,
    sound_speed: Union[None, float, str] = None,
    temperature: Optional[float] = None,
    origin: Optional[Tuple[float, float]] = None,
    ground_alt: Optional[float] = None,
    time_offset: float = 0.0,
    time_epoch: Optional[str] = None,
    time_zone: Optional[str] = None,
    max_gap: Optional[float] = None,
    skip_bad_rows: bool = False,
    estimate: Union[None, str, Sequence[str]] = None,
    wind: Optional[Tuple[float, float]] = None,
    track_sigma: Union[None, float, str] = None,
    sensor_height: Optional[float] = None,
    noise_model: str = "constant",
) -> pd.DataFrame:
    """The Cramér–Rao bound of each sensor at its true position, as `senloc crlb`."""

class FixResults:
    """The fixes of a run (see docs/python.md)."""

    document: Dict[str, Any]
    fixes: pd.DataFrame
    summary: Dict[str, int]
    estimator: str
    sigma_deg_given: Optional[float]
    origin: Optional[Dict[str, Any]]
    covariance: np.ndarray
    def __init__(self, document: Dict[str, Any]) -> None: ...
    def __len__(self) -> int: ...
    def _repr_html_(self) -> str: ...
    def to_json(self) -> str:
        """The CLI's JSON document (`senloc fix --format json`)."""

def fix(
    observations: Table,
    *,
    estimator: str = "mle",
    tuning: float = 1.5,
    sigma: Optional[float] = None,
    origin: Optional[Tuple[float, float]] = None,
) -> FixResults:
    """Fix each group's emitter from bearings at known stations, as `senloc fix`."""

class PlanResults:
    """A survey plan (see docs/python.md): the grid's predictions and the summary."""

    grid: pd.DataFrame
    """One row a point: every column of the CLI's plan.csv."""
    suggested_grid: Optional[pd.DataFrame]
    """With `suggest=True`, plan-suggested.csv's rows; else None."""
    summary: Dict[str, Any]
    """The CLI's plan.json."""
    suggestion: Optional[Dict[str, Any]]
    """With `suggest=True`, the suggested second leg (the summary's `suggestion`)."""
    def __init__(self, csv: str, suggested_csv: Optional[str], summary: Dict[str, Any]) -> None: ...
    def __len__(self) -> int: ...
    def _repr_html_(self) -> str: ...
    def to_json(self) -> str:
        """The CLI's plan.json."""

Area = Union[str, "os.PathLike[str]", Tuple[float, float, float, float], Mapping[str, Any], Table]
"""A path or box text (as `--area`), a box tuple, a GeoJSON dict or a table of sensors."""

Route = Union[str, "os.PathLike[str]", Table]
"""A route file's path, route TOML text, or a table of waypoints (x, y, speed, [z, pass])."""

def plan(
    area: Area,
    route: Route,
    *,
    scenario: Union[None, str, "os.PathLike[str]"] = None,
    sigma: Optional[float] = None,
    bias: str = "unknown",
    track_sigma: float = 0.0,
    sensor_height: float = 0.0,
    elevation_noise: bool = False,
    grid: float = 50.0,
    target_error: float = 10.0,
    suggest: bool = False,
    origin: Optional[Tuple[float, float]] = None,
    speed: Optional[float] = None,
    ground_alt: float = 0.0,
) -> PlanResults:
    """The predicted 95% radial error of a planned route over an area, as `senloc plan`."""
