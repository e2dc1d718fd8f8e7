"""params.yaml, the typed schema, layered files and -S overrides."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from bcnav_pipeline.config import Params, ParamsError, load_params, parse_override

REPO = Path(__file__).resolve().parents[1]


def _flat_keys(data, prefix=""):
    keys = set()
    for key, value in data.items():
        path = f"{prefix}{key}"
        keys.add(path)
        if isinstance(value, dict) and key != "suites":
            keys |= _flat_keys(value, path + ".")
    return keys


def test_params_yaml_holds_every_value_of_the_schema():
    on_disk = yaml.safe_load((REPO / "params.yaml").read_text())
    defaults = Params().model_dump(mode="json")
    assert _flat_keys(on_disk) == _flat_keys(defaults)
    assert load_params([REPO / "params.yaml"]) == Params.model_validate(on_disk)


def test_every_schema_field_is_documented():
    def walk(model):
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name} has no description"
            annotation = field.annotation
            if isinstance(annotation, type) and issubclass(annotation, Params.__mro__[1]):
                walk(annotation)

    walk(Params)


def test_smoke_profile_layers_over_defaults():
    params = load_params([REPO / "params.yaml", REPO / "params" / "smoke.yaml"])
    assert params.generate.episodes_per_suite < Params().generate.episodes_per_suite
    assert params.evaluate.trials_per_task < Params().evaluate.trials_per_task
    assert params.train.pretrain.epochs < Params().train.pretrain.epochs


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_misspelt_key_names_key_and_file(tmp_path):
    bad = write(tmp_path / "bad.yaml", "generate:\n  episodes_per_suit: 3\n")
    with pytest.raises(ParamsError) as err:
        load_params([REPO / "params.yaml", bad])
    assert str(err.value) == f"{bad}: unknown key 'generate.episodes_per_suit'"


def test_wrong_type_names_key_and_file(tmp_path):
    bad = write(tmp_path / "bad.yaml", "evaluate:\n  trials_per_task: lots\n")
    with pytest.raises(ParamsError, match=rf"{bad}: key 'evaluate.trials_per_task': Input should be a valid integer"):
        load_params([REPO / "params.yaml", bad])


def test_out_of_range_names_key_and_file(tmp_path):
    bad = write(tmp_path / "bad.yaml", "segment:\n  displacement_m: -2\n")
    with pytest.raises(ParamsError, match=rf"{bad}: key 'segment.displacement_m': Input should be greater than 0"):
        load_params([bad])


@pytest.mark.parametrize("key", ["sim.control_rate_hz", "sim.robot.length_m", "evaluate.start_jitter_m"])
@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_non_finite_numbers_name_key_and_file(tmp_path, key, value):
    section, *middle, leaf = key.split(".")
    text = f"{section}:\n" + "".join(f"{'  ' * (i + 1)}{part}:\n" for i, part in enumerate(middle))
    bad = write(tmp_path / "bad.yaml", text + f"{'  ' * (len(middle) + 1)}{leaf}: {value}\n")
    with pytest.raises(ParamsError) as err:
        load_params([REPO / "params.yaml", bad])
    assert str(err.value) == f"{bad}: key {key!r}: Input should be a finite number"


def test_unknown_section_in_params_yaml(tmp_path):
    bad = write(tmp_path / "params.yaml", "genrate:\n  seed: 1\n")
    with pytest.raises(ParamsError, match="unknown key 'genrate'"):
        load_params([bad])


def test_bad_yaml_and_non_mapping(tmp_path):
    with pytest.raises(ParamsError, match="not valid YAML"):
        load_params([write(tmp_path / "a.yaml", "a: [1,\n")])
    with pytest.raises(ParamsError, match="expected a mapping"):
        load_params([write(tmp_path / "b.yaml", "- 1\n- 2\n")])
    with pytest.raises(ParamsError, match="params file not found"):
        load_params([tmp_path / "missing.yaml"])


def test_overrides_parse_yaml_values():
    assert parse_override("generate.seed=3") == ("generate.seed", 3)
    assert parse_override("train.seeds=[0, 1]") == ("train.seeds", [0, 1])
    assert parse_override("parallel.executor=ray") == ("parallel.executor", "ray")
    assert parse_override("segment.displacement_m=1.5") == ("segment.displacement_m", 1.5)
    params = load_params([REPO / "params.yaml"], ["generate.seed=3", "train.seeds=[0, 1]"])
    assert params.generate.seed == 3 and params.train.seeds == [0, 1]


def test_bad_overrides_are_named():
    with pytest.raises(ParamsError, match=r"-S 'generate.seed': expected key.path=value"):
        parse_override("generate.seed")
    with pytest.raises(ParamsError, match=r"-S generate.sed=3: unknown key 'generate.sed'"):
        load_params([REPO / "params.yaml"], ["generate.sed=3"])
    with pytest.raises(ParamsError, match=r"-S parallel.executor=slurm: key 'parallel.executor'"):
        load_params([REPO / "params.yaml"], ["parallel.executor=slurm"])


def test_later_layers_win(tmp_path):
    a = write(tmp_path / "a.yaml", "generate:\n  seed: 1\n  workers: 1\n")
    b = write(tmp_path / "b.yaml", "generate:\n  seed: 2\n")
    params = load_params([a, b])
    assert (params.generate.seed, params.generate.workers) == (2, 1)


def test_slice_takes_dotted_keys():
    params = Params()
    assert params.slice(["generate.seed", "segment"]) == {
        "generate.seed": 0, "segment": {"displacement_m": 2.0, "all_phases": True}}
