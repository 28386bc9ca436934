"""The exception hierarchy: one root, builtin bases for generic handlers, helpful messages."""

from __future__ import annotations

import inspect

import pytest

import prts_verify.errors as errors
from prts_verify.errors import MissingDependencyError, PrtsError

BUILTIN_BASE = {
    "DimensionError": ValueError,
    "NonFiniteError": ValueError,
    "EmptyPolytopeError": ValueError,
    "UnboundedError": ValueError,
    "DegeneratePolytopeError": ValueError,
    "FloatResolutionError": ValueError,
    "PartitionError": ValueError,
    "OutsideDomainError": ValueError,
    "ProblemFileError": ValueError,
    "CertificateError": ValueError,
    "SolverError": RuntimeError,
    "IdentificationError": RuntimeError,
    "SimulationDivergedError": RuntimeError,
    "InexactInputError": TypeError,
    "MissingDependencyError": ImportError,
    "GraphError": ValueError,
    "UnsupportedExpressionError": NotImplementedError,
    "ResetNeededError": RuntimeError,
    "OutputPathError": OSError,
    "BudgetExceededError": RuntimeError,
    "AssumptionRefutedError": ValueError,
    "OptionError": ValueError,
    "WorldError": ValueError,
    "LogFormatError": ValueError,
}


def test_all_lists_every_exception_class():
    classes = {
        name
        for name, obj in vars(errors).items()
        if inspect.isclass(obj) and issubclass(obj, BaseException) and obj.__module__ == errors.__name__
    }
    assert classes == set(errors.__all__)
    assert classes == set(BUILTIN_BASE) | {"PrtsError"}


@pytest.mark.parametrize(("name", "base"), sorted(BUILTIN_BASE.items()))
def test_classes_subclass_root_and_builtin(name, base):
    cls = getattr(errors, name)
    assert issubclass(cls, PrtsError) and issubclass(cls, base)
    assert cls.__doc__ and cls.__doc__.strip()
    if cls is not MissingDependencyError:
        with pytest.raises(base, match="boom"):
            raise cls("boom")


def test_root_is_not_a_builtin_value_error():
    assert issubclass(PrtsError, Exception) and not issubclass(PrtsError, ValueError)


def test_missing_dependency_message_and_hint():
    e = MissingDependencyError("mujoco", extra="mujoco", purpose="the MuJoCo world")
    msg = str(e)
    assert "'mujoco' is not installed" in msg
    assert "needed for the MuJoCo world" in msg
    assert "pip install 'prts_verify[mujoco]'" in msg
    assert e.package == "mujoco"
    plain = MissingDependencyError("cvxpy")
    assert str(plain).endswith("install it with: pip install cvxpy") and "needed for" not in str(plain)
    with pytest.raises(ImportError):
        raise plain
