"""Fitting a rule base's evidence weights to a corpus: the terms found, the split, and a bad weight corrected."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.domain_db import FixtureError
from hephaestos.engine import Engine, default_rules_path
from hephaestos.simulation.corpus import write_corpus
from hephaestos.surveys.corpus import read_corpus
from hephaestos.surveys.rule_fitting import (calibrate, evidence_model, load_parameter_set, parameter_set,
                                             prepare_items, score_parameters, split_items, write_parameter_set)

DEFAULT = default_rules_path()
BAD = {"W_LENGTH": -0.084}  # long lines counted against: the default's 0.084 with its sign flipped


@pytest.fixture(scope="module")
def engine():
    return Engine.load(DEFAULT)


@pytest.fixture(scope="module")
def items(tmp_path_factory):
    folder = tmp_path_factory.mktemp("corpus")
    write_corpus(folder, 7, size=192)
    return prepare_items(read_corpus(folder))


@pytest.fixture(scope="module")
def fitted(items, engine):
    return calibrate(DEFAULT, items, holdout=0.3, seed=1, start=BAD, engine=engine)


def test_the_weights_and_the_intercept_of_the_default_rule_base(engine):
    model = evidence_model(engine.rule_base)
    assert model.groups[:6] == ("W_NFA", "W_SNR", "W_FILL", "W_RMS", "W_MOS", "W_SIGB")
    assert {"W_LENGTH", "W_CROWD", "W_SUPPORT", "W_MEET", "W_CONTINUE", "W_PIECES"} <= set(model.groups)
    assert model.weights[("evidence", "measured")][0] == "W_NFA"
    assert model.intercept == ("NFA", "W_NFA", 1.0, 1.0)  # W_NFA * (significance - NFA), no divisor
    # STRONG and the neutral values of the other terms are not weights: scaling them changes conditions
    assert "STRONG" not in model.groups and "RMS" not in model.groups


def test_the_split_is_by_item_seeded_and_disjoint():
    names = [f"item-{k}" for k in range(10)]
    training, held = split_items(names, 0.3, seed=4)
    assert len(held) == 3 and not set(training) & set(held) and sorted(training + held) == names
    assert split_items(names, 0.3, seed=4) == (training, held)
    assert split_items(names, 0.3, seed=5) != (training, held)
    with pytest.raises(ValueError, match="at least 2"):
        split_items(names[:1], 0.3, seed=0)


def test_a_bad_weight_is_corrected_and_held_out_f1_rises(fitted, items):
    assert set(fitted.held_out).isdisjoint(fitted.training) and len(fitted.held_out) == 2
    assert fitted.chosen != "start"
    assert fitted.parameters["W_LENGTH"] > 0.02  # the sign is put right
    before, after = fitted.before["held_out"]["f1"], fitted.after["held_out"]["f1"]
    assert after > before + 0.05, (before, after)
    assert fitted.after["training"]["f1"] >= fitted.before["training"]["f1"]


def test_a_good_start_is_not_made_worse_on_the_training_items(items, engine):
    fitted = calibrate(DEFAULT, items[:4], holdout=0.25, seed=0, rounds=1, engine=engine)
    assert fitted.after["training"]["f1"] >= fitted.before["training"]["f1"]
    assert dict(fitted.candidates)["start"] == pytest.approx(fitted.before["training"]["f1"])


def test_the_parameter_set_round_trips_and_scores_as_fitted(fitted, items, engine, tmp_path):
    fixture = parameter_set(fitted, "default-fitted")
    for suffix in ("yaml", "json"):
        path = tmp_path / f"set.{suffix}"
        write_parameter_set(fixture, path)
        name, overrides = load_parameter_set(path, "default")
        assert name == "default-fitted" and overrides == fitted.parameters
    held = [it for it in items if it.name in fitted.held_out]
    assert score_parameters(engine, held, overrides)[0]["f1"] == pytest.approx(fitted.after["held_out"]["f1"])
    with pytest.raises(ValueError, match="is for rule base 'default', not 'linesel-1992'"):
        load_parameter_set(tmp_path / "set.yaml", "linesel-1992")
    (tmp_path / "none.yaml").write_text("version: 1\n")
    with pytest.raises(ValueError, match="expected one rule-parameter set"):
        load_parameter_set(tmp_path / "none.yaml", "default")
    (tmp_path / "bad.yaml").write_text("version: 1\nrule_parameter_sets: [{name: x}]\n")
    with pytest.raises(FixtureError):
        load_parameter_set(tmp_path / "bad.yaml", "default")


def test_the_design_matrix_rebuilds_each_lines_log_odds(items, engine):
    from hephaestos.surveys.rule_fitting import design_matrix

    model = evidence_model(engine.rule_base)
    result = engine.enhance(items[0].drawing, scene=items[0].scene)
    x, offset = design_matrix(result, model)
    p = np.array([d.probability for d in result.lines if d.origin == "input"])
    z = np.clip(x.sum(1) + offset, -30, 30)
    assert np.allclose(1 / (1 + np.exp(-z)), p, atol=1e-6)
