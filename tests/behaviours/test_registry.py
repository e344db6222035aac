import ast
import importlib
from pathlib import Path

import pytest

import app.behaviours as behaviours
from app.behaviours import NOT_BEHAVIOURS, registry
from app.behaviours.base import BaseBehaviour

FILES = sorted(p.stem for p in Path(behaviours.__file__).parent.glob("*.py")
               if p.stem != "__init__" and p.stem not in NOT_BEHAVIOURS)


@pytest.mark.parametrize("module", FILES)
def test_every_behaviour_file_is_registered(module):
    mod = importlib.import_module(f"app.behaviours.{module}")
    classes = [v for v in vars(mod).values()
               if isinstance(v, type) and issubclass(v, BaseBehaviour) and v is not BaseBehaviour
               and v.__module__ == mod.__name__]
    assert classes, f"{module}.py defines no behaviour"
    for cls in classes:
        assert registry().get(cls.NAME) is cls, f"{cls.__name__} in {module}.py is not registered"
    # and the file says so itself, in one line
    tree = ast.parse(Path(mod.__file__).read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "register"]
    assert calls


@pytest.mark.parametrize("name", list(registry()))
def test_every_param_has_default_description_and_bounds(name):
    cls = registry()[name]
    assert cls.__doc__ or __import__(cls.__module__).__doc__
    for field, info in cls.Params.model_fields.items():
        assert info.description, f"{name}.{field} has no description"
        assert not info.is_required(), f"{name}.{field} has no default"
        if info.annotation in (int, float):
            kinds = {type(m).__name__ for m in info.metadata}
            assert kinds & {"Ge", "Gt", "Interval"} and kinds & {"Le", "Lt", "Interval"}, f"{name}.{field} unbounded"


@pytest.mark.parametrize("name", list(registry()))
def test_behaviour_declares_known_sensors_and_metrics(name):
    from app.sim.interface import SENSOR_NAMES

    cls = registry()[name]
    assert cls.SENSORS <= SENSOR_NAMES
    assert cls.METRICS and len(set(cls.METRICS)) == len(cls.METRICS)
