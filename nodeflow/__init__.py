"""nodeflow: typed nodes, YAML graphs, one scheduler for streaming and batch.

The framework knows nothing about faces; node packages (such as ``nodes``)
register their node types through the ``nodeflow.nodes`` entry point group.
"""

__version__ = "0.1.0"

from nodeflow.api import RunResult, run
from nodeflow.errors import GraphInvalid, NodeFailed, NodeflowError, Problem, UserError
from nodeflow.graph import load_graph
from nodeflow.node import Node, NoParams, RunContext, Source
from nodeflow.ports import ANY, AnyType, Array, Input, Output, PortType, Static, Value
from nodeflow.registry import REGISTRY, Registry, register

__all__ = [
    "ANY",
    "REGISTRY",
    "AnyType",
    "Array",
    "GraphInvalid",
    "Input",
    "NoParams",
    "Node",
    "NodeFailed",
    "NodeflowError",
    "Output",
    "PortType",
    "Problem",
    "Registry",
    "RunContext",
    "RunResult",
    "Source",
    "Static",
    "UserError",
    "Value",
    "__version__",
    "load_graph",
    "register",
    "run",
]
