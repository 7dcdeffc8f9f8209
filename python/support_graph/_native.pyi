"""Type stubs of support_graph._native, the extension module (re-exported by support_graph)."""

import os
from typing import Any, Iterator, Literal, Sequence, final, overload

import numpy as np
import numpy.typing as npt

_StrPath = str | os.PathLike[str]
_Intrinsics = (
    tuple[float, float, float, float] | Sequence[float] | dict[str, float] | npt.ArrayLike
)
_Regions = Literal["labels", "automatic", "detections"] | _StrPath | None
_ModelsArg = Models | _StrPath | None
_Classes = Literal["inferred", "given"]
_Method = Literal["full", "structure", "nearest"]

#: Working class names by id: CLASSES[label] names a pixel's label (0 = "unlabeled").
CLASSES: list[str]
#: The scene types (a graph's root class).
SCENE_TYPES: list[str]
#: The colour names of vertices.
COLOURS: list[str]
VERSION: str

__all__ = [
    "CLASSES",
    "COLOURS",
    "Dataset",
    "Frame",
    "Models",
    "SCENE_TYPES",
    "SceneGraph",
    "VERSION",
    "eval",
    "infer",
    "load_models",
    "open",
]

@final
class Models:
    """The five learned models of the energy."""

    @property
    def path(self) -> str | None: ...

def load_models(path: _StrPath | None = None) -> Models:
    """Reads the five KIND-model.json files of a folder; None gives the shipped models."""

@final
class SceneGraph:
    """A scene graph in the project's graph format (*.graph.json)."""

    @property
    def frame(self) -> dict[str, Any]: ...
    @property
    def scene_type(self) -> str: ...
    @property
    def vertices(self) -> list[dict[str, Any]]: ...
    @property
    def supports(self) -> list[dict[str, Any]]: ...
    @property
    def other_supports(self) -> list[dict[str, Any]]: ...
    @property
    def relations(self) -> list[dict[str, Any]]: ...
    @property
    def provenance(self) -> dict[str, Any]: ...
    @property
    def flags(self) -> list[str]: ...
    @property
    def labels(self) -> list[str]: ...
    @property
    def adjacency(self) -> npt.NDArray[np.uint8]:
        """(N, N): rows supported, columns supporting; 1 below, 2 behind."""
    def __len__(self) -> int: ...
    def __eq__(self, other: object, /) -> bool: ...
    def to_json(self) -> str:
        """The graph file's text, exactly as `support-graph infer --out` writes it."""
    @staticmethod
    def from_json(text: str) -> SceneGraph: ...
    @staticmethod
    def read(path: _StrPath) -> SceneGraph: ...
    def write(self, path: _StrPath) -> None: ...
    def to_networkx(self) -> Any:
        """A networkx.DiGraph with the vertex and edge attributes."""
    @overload
    def to_pyg(self, data: Literal[False]) -> dict[str, Any]: ...
    @overload
    def to_pyg(self, data: bool | None = None) -> Any:
        """torch_geometric.data.Data where installed, else a dict of NumPy arrays."""

@final
class Frame:
    """One RGB-D frame of a dataset."""

    @property
    def rgb(self) -> npt.NDArray[np.uint8]:
        """(H, W, 3)."""
    @property
    def depth(self) -> npt.NDArray[np.float32]:
        """(H, W) metres, NaN where missing."""
    @property
    def labels(self) -> npt.NDArray[np.uint16] | None: ...
    @property
    def instances(self) -> npt.NDArray[np.uint16] | None: ...
    @property
    def instances_derived(self) -> bool: ...
    @property
    def intrinsics(self) -> dict[str, float]: ...
    @property
    def scene_type(self) -> str | None: ...
    @property
    def name(self) -> str: ...
    @property
    def index(self) -> int: ...
    @property
    def annotated(self) -> bool: ...
    def infer(
        self,
        *,
        classes: _Classes = "inferred",
        regions: _Regions = None,
        models: _ModelsArg = None,
        method: _Method = "full",
        exact: bool = False,
    ) -> SceneGraph:
        """The method on this frame, as `support-graph infer` runs it."""
    def truth(self) -> SceneGraph | None:
        """The ground-truth graph of the frame's annotation, or None."""

@final
class Dataset:
    """Frames of a dataset: len(), indexing and iteration."""

    def __len__(self) -> int: ...
    def __getitem__(self, index: int, /) -> Frame: ...
    def __iter__(self) -> Iterator[Frame]: ...
    @property
    def names(self) -> list[str]: ...

def open(path: _StrPath, support: _StrPath | None = None) -> Dataset:
    """A NYUv2 labeled .mat, the NYUv2 samples, frame folders, `builtin` or `synth:SEED:N`."""

def infer(
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    intrinsics: _Intrinsics,
    labels: npt.NDArray[np.uint16] | None = None,
    instances: npt.NDArray[np.uint16] | None = None,
    *,
    classes: _Classes = "inferred",
    regions: _Regions = None,
    models: _ModelsArg = None,
    method: _Method = "full",
    exact: bool = False,
    name: str = "frame",
) -> SceneGraph:
    """The method on NumPy arrays: regions from labels where given, else automatic."""

@overload
def eval(
    pred: SceneGraph,
    gt: SceneGraph,
    *,
    iou: float = 0.5,
    either_wall: bool = False,
    lonely_hidden: bool = False,
) -> dict[str, Any]: ...
@overload
def eval(
    pred: Sequence[SceneGraph],
    gt: Sequence[SceneGraph],
    *,
    iou: float = 0.5,
    either_wall: bool = False,
    lonely_hidden: bool = False,
) -> dict[str, Any]:
    """support-graph eval's measures: support accuracy, Cheeger, spectral, naive, ..."""
