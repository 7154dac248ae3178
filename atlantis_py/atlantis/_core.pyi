"""Type stubs for the compiled module atlantis._core (checked against it by mypy.stubtest)."""

from collections.abc import Mapping
from os import PathLike
from typing import Any, TypeAlias, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "PRELUDE",
    "AlfaError",
    "AlfaNameError",
    "AlfaSemanticError",
    "AlfaSyntaxError",
    "AlfaTypeError",
    "AtlantisError",
    "CProgram",
    "FactBase",
    "FuelFreeRelaxation",
    "NatField",
    "NavigationError",
    "Node",
    "Program",
    "Query",
    "QueryError",
    "RobotError",
    "RobotFace",
    "RobotSpec",
    "Runtime",
    "Simulation",
    "SimulationError",
    "TacticalPlanner",
    "World",
    "WorldError",
    "WorldFace",
    "__version__",
    "assign_spins",
    "compile",
    "compile_file",
    "compile_query",
    "corridor_route_ways",
    "format",
    "grid_path",
    "grid_path_plain",
    "load_robot",
    "load_world",
    "project_to_goal",
    "read_sexp",
    "robot_from_toml",
    "suggest_spins",
    "vision_bound",
    "vision_clusters",
    "vision_clusters_seen",
    "vision_fit_boulder",
    "vision_fit_circle",
    "vision_margin",
    "vision_pieces",
    "vision_rescan",
    "vision_silhouette_cut",
    "world_from_toml",
]

__version__: str
PRELUDE: str

class AtlantisError(Exception):
    """The root of every error ATLANTIS raises on purpose."""

class AlfaError(AtlantisError):
    """An ALFA program does not compile."""

    code: str
    filename: str
    line: int
    column: int
    message: str
    rendered: str
    diagnostics: list[dict[str, Any]]

class AlfaSyntaxError(AlfaError): ...
class AlfaNameError(AlfaError): ...
class AlfaTypeError(AlfaError): ...
class AlfaSemanticError(AlfaError): ...

class SimulationError(AtlantisError):
    """A simulation cannot be set up."""

class WorldError(SimulationError):
    """A world file cannot be used."""

    filename: str
    line: int
    column: int
    message: str

class RobotError(SimulationError):
    """A robot file cannot be used."""

    filename: str
    line: int
    column: int
    message: str

_Scalar: TypeAlias = bool | int | float
_SensorValue: TypeAlias = _Scalar | npt.ArrayLike

@final
class Program:
    """A compiled ALFA program."""

    def report(self) -> dict[str, Any]: ...
    def instantiate(self) -> Runtime: ...
    def dump(self, stage: str) -> str: ...
    def run_reference(
        self, sensors: Mapping[str, npt.ArrayLike], times: npt.ArrayLike
    ) -> dict[str, np.ndarray[Any, Any]]: ...
    @property
    def filename(self) -> str: ...
    @property
    def sensors(self) -> list[str]: ...
    @property
    def actuators(self) -> list[str]: ...
    @property
    def channels(self) -> list[str]: ...
    @property
    def modules(self) -> list[str]: ...
    @property
    def state_variables(self) -> list[str]: ...
    def to_c(self, prefix: str | None = None) -> CProgram: ...

_CField: TypeAlias = tuple[str, str, int, int]

@final
class CProgram:
    """A program translated to C99: header, source and the layout of their structs."""

    @property
    def prefix(self) -> str: ...
    @property
    def header(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def channels(self) -> list[_CField]: ...
    @property
    def state_variables(self) -> list[_CField]: ...
    @property
    def modules(self) -> list[_CField]: ...
    @property
    def sensors(self) -> list[_CField]: ...
    @property
    def actuators(self) -> list[_CField]: ...
    @property
    def state_doubles(self) -> int: ...
    @property
    def math_functions(self) -> list[str]: ...

@final
class Runtime:
    """One running instance of a program."""

    def set_sensor(self, name: str, value: _SensorValue) -> None: ...
    def set_parameter(self, name: str, value: _Scalar) -> None: ...
    def step(self, now: float) -> None: ...
    def read(self, name: str) -> bool | int | float | np.ndarray[Any, np.dtype[np.float64]]: ...
    def enable(self, module: str) -> None: ...
    def disable(self, module: str) -> None: ...
    def is_enabled(self, module: str) -> bool: ...
    @property
    def cycles(self) -> int: ...
    def run(
        self, sensors: Mapping[str, npt.ArrayLike], times: npt.ArrayLike
    ) -> dict[str, np.ndarray[Any, Any]]: ...

def compile(source: str, filename: str = "<string>", *, prelude: bool = True) -> Program: ...
def compile_file(path: str | PathLike[str], *, prelude: bool = True) -> Program: ...
def format(source: str, filename: str = "<string>") -> str: ...

_Array = np.ndarray[Any, np.dtype[np.float64]]

@final
class World:
    """A world: the ground truth a simulation starts from."""

    @property
    def name(self) -> str: ...
    @property
    def bounds(self) -> tuple[float, float, float, float]: ...
    @property
    def text(self) -> str: ...
    @property
    def filename(self) -> str: ...
    def landmarks(self) -> list[tuple[str, tuple[float, float]]]: ...
    def home_base(self) -> tuple[float, float, float] | None: ...
    def default_start(self) -> tuple[float, float, float]: ...

@final
class RobotSpec:
    """A robot description."""

    @property
    def name(self) -> str: ...
    @property
    def filename(self) -> str: ...
    @property
    def control_rate(self) -> float: ...
    @property
    def physics_rate(self) -> float: ...
    @property
    def sensor_interfaces(self) -> list[str]: ...
    @property
    def actuator_interfaces(self) -> list[str]: ...

@final
class RobotFace:
    """What the robot can know."""

    @property
    def time(self) -> float: ...
    def read(self, name: str) -> bool | int | float | _Array: ...
    def enable(self, module: str) -> None: ...
    def disable(self, module: str) -> None: ...
    def is_enabled(self, module: str) -> bool: ...
    def set_parameter(self, name: str, value: float) -> None: ...
    def sensor(self, interface: str) -> float: ...
    def sensors(self) -> dict[str, float]: ...
    def frame(self) -> tuple[_Array, float] | None: ...
    def scan(self) -> tuple[_Array, _Array] | None: ...
    def martians(self) -> list[tuple[str, float, float, float]]: ...
    def photograph(self) -> list[str] | None: ...

@final
class WorldFace:
    """Ground truth, for runners, metrics and figures."""

    def poses(self) -> _Array: ...
    def contacts(self) -> _Array: ...
    def events(self) -> list[dict[str, Any]]: ...
    def pose(self) -> tuple[float, float, float]: ...
    def toys(self) -> _Array: ...
    def quarry_rocks(self) -> list[int]: ...
    def martians(self) -> _Array: ...

@final
class Simulation:
    """A run: a world, a robot and its control program on one simulated clock."""

    def __new__(
        cls,
        world: World,
        robot: RobotSpec,
        program: Program | None = None,
        *,
        seed: int = 0,
        start: tuple[float, float, float] | None = None,
        physics_rate: float | None = None,
        log_period: float = 0.1,
        realtime: bool = False,
        profile: bool = False,
        step_at_rest: bool = False,
    ) -> Simulation: ...
    def profile(self) -> dict[str, float | int] | None: ...
    def advance(self, until: float) -> None: ...
    @property
    def time(self) -> float: ...
    @property
    def robot(self) -> RobotFace: ...
    @property
    def world(self) -> WorldFace: ...

def load_world(path: str | PathLike[str]) -> World: ...
def world_from_toml(text: str, filename: str = "<string>") -> World: ...
def load_robot(path: str | PathLike[str]) -> RobotSpec: ...
def robot_from_toml(text: str, filename: str = "<string>") -> RobotSpec: ...

@final
class Node:
    """One node of S-expression text."""

    @property
    def kind(self) -> str: ...
    @property
    def value(self) -> Any: ...
    @property
    def filename(self) -> str: ...
    @property
    def line(self) -> int: ...
    @property
    def column(self) -> int: ...
    @property
    def end_line(self) -> int: ...
    @property
    def end_column(self) -> int: ...
    @property
    def text(self) -> str: ...
    @property
    def head(self) -> str | None: ...

def read_sexp(text: str, filename: str = "<string>") -> list[Node]: ...

class QueryError(AtlantisError):
    """A fact or a query of the fact database is malformed."""

    code: str
    filename: str
    line: int
    column: int
    message: str

_Atom = str | int | float
_FactTuple = tuple[_Atom, ...]

@final
class FactBase:
    """The shared fact database: ground facts with time stamps and optional lifetimes."""

    def __init__(self) -> None: ...
    def assert_fact(
        self,
        text_or_terms: str | _FactTuple | list[_FactTuple],
        time: float = 0.0,
        lifetime: float | None = None,
    ) -> int: ...
    def retract(self, pattern: str) -> int: ...
    def query(self, query: str, now: float = 0.0) -> list[dict[str, object]]: ...
    def holds(self, query: str, now: float = 0.0) -> bool: ...
    def compile(self, query: str, filename: str = "<query>") -> Query: ...
    def facts(self, now: float | None = None) -> list[str]: ...
    def expire(self, now: float) -> int: ...
    def clear(self) -> None: ...
    @property
    def generation(self) -> int: ...
    def generation_of(self, *predicates: str) -> int: ...
    def next_expiry(self, now: float) -> float: ...
    def __len__(self) -> int: ...

@final
class Query:
    """A query compiled once, to evaluate many times against any FactBase."""

    def solutions(self, db: FactBase, now: float = 0.0) -> list[dict[str, object]]: ...
    def holds(self, db: FactBase, now: float = 0.0) -> bool: ...
    def first(self, db: FactBase, now: float = 0.0) -> dict[str, object] | None: ...
    @property
    def variables(self) -> list[str]: ...
    @property
    def text(self) -> str: ...

def compile_query(query: str, filename: str = "<query>") -> Query: ...

# --- navigation (core_rs/nav): NaTs, spins, tactical and strategic planners, grid paths ------

class NavigationError(AtlantisError):
    """A navigation kernel refuses its input or finds no path; carries ``code``."""

    code: str

_Pose3: TypeAlias = tuple[float, float, float]

@final
class NatField:
    """A substrate NaT and its modifier NaTs (boulders ``(x, y, radius, spin)``, spin +1
    counter-clockwise, -1 clockwise): the field whose gradient the robot follows."""

    def __new__(
        cls,
        boulders: list[tuple[float, float, float, int]],
        *,
        goal: tuple[float, float] | None = None,
        direction: float | None = None,
        trajectory: list[tuple[float, float]] | None = None,
        clearance: float = 1.0,
        influence: float = 3.0,
        lookahead: float = 2.0,
        trajectory_lookahead: float = 2.0,
    ) -> NatField: ...
    def gradient(self, x: float, y: float, heading: float) -> tuple[float, float, bool]: ...
    def points_into(self, x: float, y: float, dx: float, dy: float) -> bool: ...
    @property
    def boulders(self) -> list[tuple[float, float, float, int]]: ...
    @property
    def goal(self) -> tuple[float, float] | None: ...
    @property
    def clearance(self) -> float: ...
    def with_spins(self, spins: list[int]) -> NatField: ...

@final
class TacticalPlanner:
    """The tactical planner of 5.4.3.2 for one robot."""

    def __new__(
        cls,
        *,
        length: float,
        width: float,
        min_turn_radius: float,
        step: float = 0.25,
        horizon: float = 6.0,
        steer_gain: float = 0.5,
        margin: float = 0.1,
        max_backup: float = 4.0,
        skid_leg: float = 1.0,
        forward_shuffles: bool = False,
    ) -> TacticalPlanner: ...
    def project(self, field: NatField, pose: _Pose3, distance: float) -> list[_Pose3]: ...
    def backing_arc(
        self, field: NatField, pose: _Pose3, distance: float
    ) -> tuple[float, list[_Pose3]]: ...
    def shuffle(
        self,
        field: NatField,
        pose: _Pose3,
        max_legs: int,
        leg: float | None = None,
        forward_first: bool = False,
    ) -> tuple[float, int, list[_Pose3]]: ...
    @property
    def shuffles(self) -> list[tuple[bool, float]]: ...
    def first_hit(self, field: NatField, poses: list[_Pose3]) -> int | None: ...
    def plan(self, field: NatField, pose: _Pose3) -> tuple[str, float, list[_Pose3]]: ...
    def steer(self, error: float) -> float: ...

# --- the vision mapper's kernels (core_rs/nav/src/vision.rs) ---------------------------------

def vision_clusters(xy: npt.NDArray[np.float64], cell: float) -> list[npt.NDArray[np.int64]]: ...
def vision_clusters_seen(
    xy: npt.NDArray[np.float64], frame: npt.NDArray[np.int64], cell: float
) -> tuple[list[npt.NDArray[np.int64]], list[int], list[int]]: ...
def vision_bound(
    xy: npt.NDArray[np.float64],
    frame: npt.NDArray[np.int64],
    sigma: npt.NDArray[np.float64],
    seq: npt.NDArray[np.int64],
    *,
    cell: float,
    cluster_points: int,
    min_frames: int,
    patience: int,
    newest_frame: int,
) -> tuple[npt.NDArray[np.int64] | None, list[npt.NDArray[np.int64]], list[int], list[int]]: ...
def vision_pieces(
    xy: npt.NDArray[np.float64],
    views: npt.NDArray[np.float64],
    sigma: npt.NDArray[np.float64],
    members: npt.NDArray[np.int64],
    *,
    wall_length: float,
    piece: float,
) -> list[npt.NDArray[np.int64]]: ...
def vision_margin(
    xy: npt.NDArray[np.float64],
    view: npt.NDArray[np.float64],
    sigma: npt.NDArray[np.float64],
    edge: npt.NDArray[np.bool_],
    frame: npt.NDArray[np.int64],
    part: npt.NDArray[np.int64],
    circle: tuple[float, float, float],
    cluster: npt.NDArray[np.int64] | None = None,
    *,
    column: float,
    cut_reach: float,
    wall_length: float,
    sigmas: float = 2.0,
    share: float = 99.0,
    depth_ratio: float = 1.0,
    spread_seen: float = 0.5,
) -> float: ...
def vision_rescan(
    local: npt.NDArray[np.float64],
    ranges: npt.NDArray[np.float64],
    xy: npt.NDArray[np.float64],
    sigma: npt.NDArray[np.float64],
    pose: tuple[float, float, float],
    *,
    pan: float,
    fov: float,
    width: float,
    bins: int,
    clear_range: float,
    min_range: float,
    noise: float,
) -> npt.NDArray[np.int64]: ...
def vision_silhouette_cut(
    every: npt.NDArray[np.float64],
    ranges: npt.NDArray[np.float64],
    kept: npt.NDArray[np.float64],
    kept_ranges: npt.NDArray[np.float64],
    *,
    pan: float,
    fov: float,
    column: float,
    columns: int,
    occlusion_step: float,
    noise: float,
) -> npt.NDArray[np.bool_]: ...
def vision_fit_circle(
    xy: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64] | None = None,
    viewpoints: npt.NDArray[np.float64] | None = None,
    *,
    min_radius: float = 0.05,
    max_radius: float = 5.0,
    iterations: int = 40,
) -> tuple[float, float, float]: ...
def vision_fit_boulder(
    xy: npt.NDArray[np.float64],
    views: npt.NDArray[np.float64],
    sigma: npt.NDArray[np.float64],
    *,
    outlier: float,
    min_points: int,
    min_radius: float,
    max_radius: float,
    iterations: int = 40,
) -> tuple[float, float, float]: ...
def assign_spins(
    pose: _Pose3,
    goal: tuple[float, float],
    boulders: list[tuple[float, float, float]],
    *,
    forced: bool,
    length: float,
    width: float,
    min_turn_radius: float,
    heading_range: float = 10.0,
    margin: float = 0.2,
) -> list[tuple[int, str]]: ...
def project_to_goal(
    field: NatField, start: _Pose3, *, step: float = 0.5, max_length: float = 200.0
) -> tuple[list[tuple[float, float]], float, bool]: ...
def suggest_spins(
    field: NatField,
    start: _Pose3,
    *,
    step: float = 0.5,
    max_length: float = 200.0,
    band: float = 2.0,
    min_gain: float = 1.0,
    max_changes: int = 3,
) -> list[tuple[int, int, float]]: ...
def grid_path(
    start: tuple[float, float],
    goal: tuple[float, float],
    obstacles: list[tuple[float, float, float]],
    bounds: tuple[float, float, float, float],
    *,
    cell: float = 0.25,
    clearance: float = 0.8,
    margin: float = 0.6,
    soft_cost: float = 4.0,
    start_escape: float = 2.0,
    known: list[tuple[int, int]] | None = None,
    known_cell: float = 1.0,
    unknown_cost: float = 1.0,
) -> list[tuple[float, float]]: ...
def grid_path_plain(
    start: tuple[float, float],
    goal: tuple[float, float],
    obstacles: list[tuple[float, float, float]],
    bounds: tuple[float, float, float, float],
    *,
    cell: float = 0.25,
    clearance: float = 0.8,
    margin: float = 0.6,
    soft_cost: float = 4.0,
    start_escape: float = 2.0,
    known: list[tuple[int, int]] | None = None,
    known_cell: float = 1.0,
    unknown_cost: float = 1.0,
) -> list[tuple[float, float]]: ...

# --- the corridor planner's ways over unknown ground (core_rs/nav/src/corridor_graph.rs) -----

def corridor_route_ways(
    points: list[tuple[float, float]],
    boulders: list[tuple[float, float, float]],
    clearance: float,
    seconds: float | None = None,
) -> npt.NDArray[np.float64]: ...

# --- the task planner's fuel-free relaxation (core_rs/plan/src/relaxed.rs) ---------------------

@final
class FuelFreeRelaxation:
    def __new__(
        cls,
        travel: list[list[int]],
        start: int,
        home: int,
        quarries: list[tuple[int, list[int], int | None]],
        sites: list[tuple[int, int]],
        group_dest: list[int],
        group_colour: list[int],
        home_dest: int,
        dests: int,
        storage: int,
        durations: tuple[int, int, int],
        need: list[int],
        limit: int,
        guided: bool = True,
    ) -> FuelFreeRelaxation: ...
    def value(
        self,
        at: int,
        need: list[int],
        load: list[int],
        stock: list[int],
        budget: int | None = None,
    ) -> int | None: ...
    def give_up_after(self, seconds: float) -> None: ...
    @property
    def states(self) -> int: ...
