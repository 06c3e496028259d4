"""Every public function, class and method of bmc has a numpydoc docstring that documents it."""

from __future__ import annotations

import enum
import importlib
import inspect
import pkgutil

import numpydoc.validate
import pytest

import bmc

# The checks that make a docstring useful: it exists, has a summary, documents every parameter
# (with a type and nothing that is not there), has a Returns section where a value is returned,
# and uses numpydoc's sections in order.
REQUIRED = {"GL08", "SS01", "PR01", "PR02", "PR04", "RT01", "GL06", "GL07"}


def _public_objects():
    for info in pkgutil.walk_packages(bmc.__path__, "bmc."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}"
            elif inspect.isclass(obj):
                yield f"{module.__name__}.{name}"
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if inspect.isfunction(member) or isinstance(member, property | classmethod):
                        yield f"{module.__name__}.{name}.{attr}"


PUBLIC = sorted(set(_public_objects()))


def test_public_api_is_found():
    # Guards the walk itself: if it found nothing, the test below would pass vacuously.
    assert "bmc.compose.compose" in PUBLIC
    assert "bmc.compose.PTable" in PUBLIC
    assert len(PUBLIC) > 50


def _has_no_constructor(name: str) -> bool:
    """Protocols and enums: there is no constructor of theirs to document."""
    parts = name.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return inspect.isclass(obj) and (
            getattr(obj, "_is_protocol", False) or issubclass(obj, enum.Enum)
        )
    return False


@pytest.mark.parametrize("name", PUBLIC)
def test_numpydoc(name):
    result = numpydoc.validate.validate(name)
    required = REQUIRED - {"PR01"} if _has_no_constructor(name) else REQUIRED
    errors = [f"{code}: {msg}" for code, msg in result["errors"] if code in required]
    assert not errors, f"{name}: " + "; ".join(errors)
