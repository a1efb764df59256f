import json

import pytest

from erl_lite import ERLConfig, LapRepConfig, erl_preset, get_budget, parse_overrides, replace


def test_budget_from_environment(monkeypatch):
    monkeypatch.setenv("ERL_BUDGET", "paper")
    assert get_budget() == "paper"
    assert get_budget("smoke") == "smoke"
    monkeypatch.delenv("ERL_BUDGET")
    assert get_budget() == "book"
    monkeypatch.setenv("ERL_BUDGET", "huge")
    with pytest.raises(ValueError, match="unknown budget 'huge'; known budgets: smoke, book, paper"):
        get_budget()


def test_presets_are_appendix_b():
    from erl_lite.config import HORIZON_FACTOR, paper_config

    assert erl_preset("umaze", "paper").horizon == HORIZON_FACTOR * 90  # the one named departure in K
    u = paper_config(erl_preset("umaze", "paper"))
    assert (u.p_reset, u.p_rw, u.horizon, u.skill_length, u.num_walkers, u.num_skills) == (0.3, 0.4, 90, 30, 32, 3)
    t = paper_config(erl_preset("tmaze", "paper"))
    assert (t.p_reset, t.p_rw, t.horizon, t.skill_length, t.num_walkers, t.num_skills) == (0.2, 0.4, 40, 20, 48, 2)
    f = paper_config(erl_preset("fourrooms", "paper"))
    assert (f.p_reset, f.p_rw, f.horizon, f.skill_length, f.num_walkers, f.num_skills) == (0.25, 0.5, 60, 20, 32, 3)
    assert (u.beta, u.boredom_weight, u.dim, u.lr, u.entropy_hi, u.entropy_low) == (0.2, 2.0, 2, 1e-3, 0.3, 0.1)
    assert u.num_updates == 7000  # 700 epochs x 10 updates
    assert erl_preset("umaze", "smoke").num_updates < erl_preset("umaze", "book").num_updates
    assert all(erl_preset(m, "paper").num_updates == 7000 for m in ("umaze", "tmaze", "fourrooms"))


def test_book_budget_lengths_per_maze():
    # config.BUDGET_UPDATES_BY_MAZE: per maze, never more than the paper's; the T-maze and 4-rooms at the paper's
    book = [erl_preset(m, "book").num_updates for m in ("umaze", "tmaze", "fourrooms")]
    assert all(n <= erl_preset("umaze", "paper").num_updates for n in book)
    assert book[1:] == [erl_preset(m, "paper").num_updates for m in ("tmaze", "fourrooms")]
    assert erl_preset("tmaze", "smoke").num_updates == erl_preset("umaze", "smoke").num_updates


def test_every_budget_table_names_every_budget():
    from erl_lite import config as C

    tables = {name: value for name, value in vars(C).items()
              if name.isupper() and isinstance(value, dict) and set(value) & set(C.BUDGETS)}
    assert {"BUDGET_UPDATES", "BUDGET_UPDATES_BY_MAZE", "LAPREP_BUDGET_UPDATES", "SKILL_UPDATES",
            "COVERAGE_BUDGETS", "EVAL_BUDGET_BATCHES", "EVAL_BUDGET_SEEDS"} <= set(tables)
    for name, table in tables.items():
        assert tuple(table) == C.BUDGETS, name


def test_preset_for_a_layout_file(tmp_path):
    path = tmp_path / "line.txt"
    path.write_text("#" * 43 + "\n#S" + "." * 40 + "#\n" + "#" * 43 + "\n")
    cfg = erl_preset(str(path), "smoke")
    assert cfg.horizon == 2 * 40 and cfg.skill_length <= cfg.horizon  # K ~ furthest (40), doubled


@pytest.mark.parametrize("kwargs, message", [
    (dict(p_reset=-0.1), "p_reset is a probability"),
    (dict(p_rw=1.5), "p_rw is a probability"),
    (dict(p_reset=0.0), "p_reset must be > 0"),
    (dict(skill_length=0), "skill_length must be an integer >= 1"),
    (dict(skill_length=100, horizon=90), "skill_length"),
    (dict(prior="teleport"), "prior must be one of"),
    (dict(boredom_norm="l1"), "boredom_norm must be one of"),
    (dict(boredom_weight=-1.0), "boredom_weight must be >= 0"),
    (dict(beta=float("nan")), "beta must be >= 0"),
])
def test_bad_values_are_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ERLConfig(**kwargs)


def test_unknown_keys_are_errors():
    with pytest.raises(ValueError, match="unknown config key.*colour.*valid keys: beta"):
        replace(ERLConfig(), colour="red")
    with pytest.raises(ValueError, match="unknown config key 'colour'"):
        parse_overrides(ERLConfig(), ["colour=red"])
    with pytest.raises(ValueError, match="unknown config key"):
        erl_preset("umaze", "smoke", colour="red")


def test_parse_overrides_types():
    cfg = ERLConfig()
    assert parse_overrides(cfg, ["boredom_weight=0", "dim=3", "boredom_norm=sq"]) == \
        {"boredom_weight": 0.0, "dim": 3, "boredom_norm": "sq"}
    with pytest.raises(ValueError, match="bad value for dim"):
        parse_overrides(cfg, ["dim=two"])
    with pytest.raises(ValueError, match="expected key=value"):
        parse_overrides(cfg, ["dim"])


def test_laprep_config_checks():
    with pytest.raises(ValueError, match="p_reset"):
        LapRepConfig(p_reset=2.0)
    assert LapRepConfig(prior="uniform").prior == "uniform"


def test_deviations_name_every_departure_from_the_paper():
    from erl_lite import deviations, laprep_preset
    from erl_lite.config import paper_config

    paper = paper_config(erl_preset("tmaze", "book"))
    assert deviations(paper) == []
    devs = {d["field"]: d for d in deviations(erl_preset("umaze", "book", boredom_weight=0.0))}
    assert devs["boredom_weight"]["paper"] == 2.0 and devs["boredom_weight"]["used"] == 0.0
    assert devs["num_updates"]["paper"] == 7000
    lap = {d["field"]: d for d in deviations(laprep_preset("umaze", "paper"))}
    assert set(lap) == {"beta"} and lap["beta"]["paper"] == 1.0


def test_the_ppo_fields_are_part_of_a_runs_identity_only_when_ppo_trains_the_skills():
    from erl_lite.config import PPO_FIELDS, mujoco_preset, replace, same_run, to_dict
    from erl_lite.runs import config_hash

    a2c = mujoco_preset("pointmaze", "smoke")
    assert a2c.low_update == "a2c"
    other = replace(a2c, ppo_epochs=5, ppo_minibatches=4, gae_lambda=0.5)  # read by nothing in an A2C run
    assert same_run(to_dict(other), a2c) and config_hash(other) == config_hash(a2c)
    ppo = replace(a2c, low_update="ppo")
    for field in PPO_FIELDS:
        changed = replace(ppo, **{field: getattr(ppo, field) * 0.5})
        assert not same_run(to_dict(changed), ppo) and config_hash(changed) != config_hash(ppo), field
    assert not same_run(to_dict(a2c), ppo) and not same_run(dict(to_dict(a2c), seed=1), a2c)
    stored = json.loads(json.dumps(to_dict(replace(a2c, seed=3))))  # as read back from config.json
    assert same_run(stored, replace(a2c, seed=3))


def test_a_field_added_later_keeps_the_identity_of_older_runs_at_its_original_value():
    from erl_lite.config import LATER_FIELDS, identity, mujoco_preset, replace, to_dict
    from erl_lite.runs import config_hash

    cfg = mujoco_preset("pointmaze", "smoke")
    before = {k: v for k, v in to_dict(cfg).items() if k not in LATER_FIELDS}  # a config saved before the fields
    assert identity(cfg) == identity(before) == before
    for field, value in (("representation", "position"), ("low_update", "ppo"), ("obs_norm", True)):
        changed = replace(cfg, **{field: value})
        assert identity(changed) != before and config_hash(changed) != config_hash(cfg)
