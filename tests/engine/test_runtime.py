"""The compiler and the durable_rules runtime: passes, sessions, completion, errors, isolation, threads."""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from hephaestos.engine import Engine, default_rules_path
from hephaestos.engine.compiler import ACTION_PREFIX, END_ACTION, PASSES, SENTINEL_KIND, compile_rule_base, normalise, plan
from hephaestos.engine.language import RuleBaseError, ast, parse_expression
from hephaestos.engine.runtime import EngineError, RuleHost, probability_of
from hephaestos.models import Line, LineAttributes, LineDrawing


def rule_base_file(tmp_path: Path, body: str, name: str = "test-rules") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(f'name: {name}\nversion: "1"\n' + body, encoding="utf-8")
    return path


def one_rule_base(when: str, target: str = "line", params=()) -> ast.RuleBase:
    rule = ast.Rule("r", "", 0, 0, target, parse_expression(when), (ast.Action("reject"),))
    parameters = tuple(ast.Parameter(p, ast.Number(50.0), "px") for p in params)
    return ast.RuleBase("t", "1", "", parameters, ast.Number(10.0), (ast.Stage("s", "", (rule,)),), "<test>")


def drawing(*segments, attributes=None) -> LineDrawing:
    attributes = attributes or {}
    lines = [
        Line(id=k, x1=s[0], y1=s[1], x2=s[2], y2=s[3], attributes=attributes.get(k, LineAttributes()))
        for k, s in enumerate(segments, start=1)
    ]
    return LineDrawing(width=300, height=300, lines=lines)


# ---------------------------------------------------------------- compiler
def test_compiler_is_a_named_list_of_passes():
    assert [name for name, _ in PASSES] == ["normalise", "plan", "emit"]
    compiled = compile_rule_base(one_rule_base("length > 5"))
    assert set(compiled.timings) == {"normalise", "plan", "emit"}


def test_chains_are_split_and_not_is_pushed_into_comparisons():
    normal = normalise(one_rule_base("20 <= length <= 50 and not (angle_like < 3)".replace("angle_like", "length")))
    conjuncts = normal.stages[0][0].conjuncts
    assert [(c.ops, c.operands[1]) for c in conjuncts] == [
        (("<=",), ast.Name(("length",))),
        (("<=",), ast.Number(50.0)),
        ((">=",), ast.Number(3.0)),
    ]


@pytest.mark.parametrize(
    "when, target, want",
    [
        ("length > 5", "line", {"$gt": {"length": 5.0}}),
        ("5 < length", "line", {"$gt": {"length": 5.0}}),
        ("angle < 5 deg", "pair", {"$lt": {"angle": 5.0}}),
        ("b.probability == 1.0", "pair", {"b_probability": 1.0}),
        ("status == \"kept\"", "line", {"status": "kept"}),
        ("straight", "line", {"straight": True}),
        ("not a.straight", "pair", {"a_straight": False}),
        ("length < 5 or length > 50", "line", {"$or": [{"$lt": {"length": 5.0}}, {"$gt": {"length": 50.0}}]}),
        ("id == 3", "line", {"lid": 3.0}),
        ("not (contrast < 3)", "line", {"$gte": {"contrast": 3.0}}),  # unknown stays unknown: false in both
        ("not (straight or length < 3)", "line", {"straight": False}),  # and length >= 3: see below
        ("contrast != 3", "line", {"$neq": {"contrast": 3.0}}),
    ],
)
def test_comparisons_with_constants_go_to_durable(when, target, want):
    prule = plan(normalise(one_rule_base(when, target))).stages[0].rules[0]
    assert [t.to_durable() for t in prule.tests][:1] == [want]
    if when.startswith("not (straight"):
        assert [t.to_durable() for t in prule.tests][1:] == [{"$gte": {"length": 3.0}}]
    else:
        assert len(prule.tests) == 1
    assert prule.derived == ()


@pytest.mark.parametrize(
    "when, kind, test",
    [
        ("length > MAX", "bool", {"x0_0": True}),  # a parameter: lifted, the value stays out of the dict
        ("length > 2 * a_param", "bool", {"x0_0": True}),
        ("contrast > steepness", "bool", {"x0_0": True}),  # field against field
        ("abs(direction - 90) < 5", "number", {"$lt": {"x0_0": 5.0}}),  # arithmetic: lifted as a number
        ("count(distance < 3) >= 2", "number", {"$gte": {"x0_0": 2.0}}),
        ("any(distance < MAX and other.probability == 1.0)", "bool", {"x0_0": True}),
    ],
)
def test_what_durable_cannot_express_is_lifted(when, kind, test):
    prule = plan(normalise(one_rule_base(when, params=("MAX", "a_param")))).stages[0].rules[0]
    assert [t.to_durable() for t in prule.tests] == [test]
    [derived] = prule.derived
    assert derived.kind == kind and derived.name == "x0_0"


def test_compiled_rulesets_hold_no_parameter_values():
    engine = Engine.load(default_rules_path("linesel-1992"))
    text = json.dumps([s.ruleset for s in engine.compiled.stages])
    for value in ("50", "20", "15"):  # MAXLINELENGTH, MINLINELENGTH, DISTANCE1
        assert value not in text.replace("1000", "")
    # registering copied the dicts: durable deletes "run" from what it registers
    assert all("run" in rule for s in engine.compiled.stages for rule in s.ruleset.values())


# ---------------------------------------------------------------- durable sessions
def hand_ruleset(host: RuleHost, name: str) -> None:
    host.register_rulesets(
        {
            name: {
                "r0": {"all": [{"m": {"$and": [{"t": "line"}, {"$gt": {"length": 10}}]}}], "cap": 1000, "run": ACTION_PREFIX + "r0"},
                "end": {"all": [{"m": {"t": SENTINEL_KIND}}], "run": END_ACTION},
            }
        }
    )


def test_every_activation_arrives_before_the_session_returns():
    # 30,000 facts: without our own fact ids durable_rules lost one to a hash collision.
    host = RuleHost()
    hand_ruleset(host, "t-complete")
    n = 30_000
    facts = [{"t": "line", "id": f"l{i}", "lid": i, "length": 11.0 + i % 7} for i in range(n)]
    got = host.run_session("t-complete", facts)
    assert sorted(got["r0"]) == list(range(n))
    assert host._sessions == {}


def test_facts_matching_no_rule_do_not_stop_the_others():
    host = RuleHost()
    hand_ruleset(host, "t-unhandled")
    facts = [{"t": "line", "id": f"l{i}", "lid": i, "length": float(i)} for i in range(20)]
    assert sorted(host.run_session("t-unhandled", facts)["r0"]) == list(range(11, 20))


def test_an_exception_inside_an_action_reaches_the_caller():
    host = RuleHost()
    hand_ruleset(host, "t-error")
    with pytest.raises(KeyError):  # a fact without our key "lid": the action fails inside durable
        host.run_session("t-error", [{"t": "line", "id": "x", "length": 20.0}])
    assert host._sessions == {}
    # the session was deleted: the next one starts clean
    assert host.run_session("t-error", [{"t": "line", "id": "y", "lid": 7, "length": 20.0}]) == {"r0": [7]}


def test_no_dispatcher_threads_are_started():
    before = threading.active_count()
    hosts = [RuleHost() for _ in range(3)]
    assert threading.active_count() == before
    assert len(hosts) == 3


# ---------------------------------------------------------------- semantics
def test_salience_then_file_order_first_set_probability_wins(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: s
    rules:
      - {id: low, when: length > 0, then: [{set_probability: 0.9}]}
      - {id: high, salience: 5, when: length > 0, then: [{set_probability: 0.2}]}
      - {id: later, when: length > 0, then: [{set_probability: 0.6}]}
""",
    )
    result = Engine.load(path).enhance(drawing((0, 0, 10, 0)))
    line = result.lines[0]
    assert line.probability == 0.2
    assert [(f.rule, f.value, f.overridden) for f in line.fired] == [
        ("high", 0.2, False),
        ("low", 0.9, True),
        ("later", 0.6, True),
    ]


def test_evidence_adds_in_log_odds(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: s
    rules:
      - {id: prior, when: length > 0, then: [{set_probability: 0.5}]}
      - {id: e1, when: length > 0, then: [{add_evidence: 0.5493061443340549}]}
      - {id: e2, when: length > 5, then: [{add_evidence: 0.5493061443340549}]}
""",
    )
    result = Engine.load(path).enhance(drawing((0, 0, 10, 0), (0, 50, 3, 50)))
    assert result.lines[0].probability == pytest.approx(0.75)  # logit 0 + log(3)
    assert result.lines[1].probability == pytest.approx(1 / (1 + math.exp(-0.5493061443340549)))


def test_exact_priors_stay_exact():
    assert probability_of(np.array([1.0, 0.0, np.nan]), np.zeros(3)).tolist() == [1.0, 0.0, 0.5]
    assert probability_of(np.array([1.0]), np.array([-1.0]))[0] < 1.0


def test_unmeasured_attributes_follow_the_evaluator(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: s
    rules:
      - {id: bright, when: contrast > 5, then: [{add_evidence: 1}]}
      - {id: not-bright, when: not (contrast > 5), then: [{add_evidence: -1}]}
      - {id: bright-or-long, when: contrast > 5 or length > 5, then: [{add_evidence: 0.5}]}
      - {id: bright-or-long-lifted, when: contrast > 2 * 2.5 or length > 2 * 2.5, then: [{add_evidence: 0.5}]}
""",
    )
    result = Engine.load(path).enhance(
        drawing((0, 0, 10, 0), (0, 50, 10, 50), attributes={1: LineAttributes(contrast=9.0)})
    )
    assert [f.rule for f in result.lines[0].fired] == ["bright", "bright-or-long", "bright-or-long-lifted"]
    # No contrast measured: "contrast > 5" and its negation are both unknown, neither fires; "unknown
    # or true" is true, whether durable tests it ($or) or the evaluator (lifted).
    assert [f.rule for f in result.lines[1].fired] == ["bright-or-long", "bright-or-long-lifted"]


def test_rejected_lines_take_no_part_in_later_stages(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: first
    rules:
      - {id: drop-short, when: length < 5, then: [reject]}
  - name: second
    rules:
      - {id: everyone, when: length >= 0, then: [{set_probability: 0.9}]}
""",
    )
    result = Engine.load(path).enhance(drawing((0, 0, 3, 0), (0, 50, 30, 50)))
    assert [f.rule for f in result.lines[0].fired] == ["drop-short"]
    assert [f.rule for f in result.lines[1].fired] == ["everyone"]


def test_stage_sees_a_snapshot(tmp_path):
    # "b" reads the probability the previous stage left: 0.5, though "a" sets 1.0 in the same stage.
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: s
    rules:
      - {id: a, when: length > 0, then: [{set_probability: 1.0}]}
      - {id: b, when: probability == 0.5, then: [{add_evidence: -1}]}
""",
    )
    fired = Engine.load(path).enhance(drawing((0, 0, 10, 0))).lines[0].fired
    assert [f.rule for f in fired] == ["a", "b"]


def test_action_value_out_of_range_names_the_rule(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: s
    rules:
      - {id: too-much, when: length > 0, then: [{set_probability: probability + 0.6}]}
""",
    )
    with pytest.raises(EngineError, match=r"test-rules.yaml:\d+:\d+: rule too-much: set_probability gave 1.1 for line 1"):
        Engine.load(path).enhance(drawing((0, 0, 10, 0)))


def test_unknown_override_is_an_error():
    engine = Engine.load(default_rules_path("linesel-1992"))
    with pytest.raises(RuleBaseError, match="E600.*MAXLINELENGHT.*did you mean 'MAXLINELENGTH'"):
        engine.enhance(drawing((0, 0, 10, 0)), parameters={"MAXLINELENGHT": 3})


def test_scene_derived_parameter(tmp_path):
    from hephaestos.models import SceneContext

    path = rule_base_file(
        tmp_path,
        """parameters:
  MAXLEN: {default: "0.5 * scene.longest_expected_line_px", unit: px, doc: half the longest line}
stages:
  - name: s
    rules:
      - {id: long, when: length > MAXLEN, then: [{set_probability: 1.0}]}
""",
    )
    engine = Engine.load(path)
    d = drawing((0, 0, 30, 0))
    assert engine.enhance(d, scene=SceneContext(longest_expected_line_px=100)).lines[0].fired == []
    assert engine.enhance(d, scene=SceneContext(longest_expected_line_px=50)).lines[0].probability == 1.0


# ---------------------------------------------------------------- isolation and threads
def random_drawing(n: int, seed: int) -> LineDrawing:
    rng = np.random.default_rng(seed)
    length = rng.choice([8.0, 25.0, 40.0, 80.0], size=n)
    angle = np.radians(rng.choice([0.0, 90.0], size=n) + rng.normal(0, 2, n))
    x, y = rng.uniform(0, 300, n), rng.uniform(0, 300, n)
    segs = np.stack([x, y, x + length * np.cos(angle), y + length * np.sin(angle)], axis=1)
    return drawing(*[tuple(s) for s in segs.tolist()])


def test_two_rule_bases_in_one_process_do_not_interfere(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: certain
    rules:
      - {id: reject-all, when: length >= 0, then: [{reject: everything}]}
""",
    )
    thesis, other, thesis_again = (
        Engine.load(default_rules_path("linesel-1992")),
        Engine.load(path),
        Engine.load(default_rules_path("linesel-1992")),
    )
    names = [s.ruleset_name for e in (thesis, other, thesis_again) for s in e.compiled.stages]
    assert len(names) == len(set(names))
    d = random_drawing(150, seed=1)
    alone = thesis.enhance(d).model_dump_json(exclude={"stages"})
    assert all(line.status == "rejected" for line in other.enhance(d).lines)
    assert thesis.enhance(d).model_dump_json(exclude={"stages"}) == alone
    assert thesis_again.enhance(d).model_dump_json(exclude={"stages", "rule_base_source"}) == thesis.enhance(
        d
    ).model_dump_json(exclude={"stages", "rule_base_source"})


def test_threads_share_one_engine():
    engine = Engine.load(default_rules_path("linesel-1992"))
    drawings = [random_drawing(120, seed=s) for s in range(8)]
    want = [engine.enhance(d).model_dump_json(exclude={"stages"}) for d in drawings]
    got: dict[int, str] = {}
    errors = []

    def work(k: int) -> None:
        try:
            for i in range(k, len(drawings), 4):
                got[i] = engine.enhance(drawings[i]).model_dump_json(exclude={"stages"})
        except BaseException as error:  # surfaced below
            errors.append(error)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert [got[i] for i in range(len(drawings))] == want


CONDITIONS = [
    "length > 20",
    "20 <= length <= 50 and contrast >= 10",
    "not (contrast < 10) or steepness > 3",
    "contrast != 12 and not straight",
    "abs(direction - 90) < 30",
    "contrast > steepness * 3",
    "length > MAXLEN and (straight or mos < 5)",
    "not (length < 10 and contrast > 15)",
    "any(distance < 8 and other.length > length)",
    "count(angle > 45) >= 2 and length < MAXLEN",
]


def test_compiled_rules_fire_exactly_where_their_conditions_hold(tmp_path):
    # durable tests plus lifted fields must agree with evaluating each `when` directly in numpy,
    # unmeasured attributes included (three-valued logic).
    from hephaestos.engine.language import RelationEnv, evaluate
    from hephaestos.geometry.pairs import candidate_pairs, pair_relations

    rules = "\n".join(f"      - {{id: c{k}, when: \"{c}\", then: [{{add_evidence: 0.1}}]}}" for k, c in enumerate(CONDITIONS))
    path = rule_base_file(
        tmp_path,
        "parameters:\n  MAXLEN: {default: 40, unit: px, doc: a length}\nrelations:\n  radius: 8\n"
        f"stages:\n  - name: s\n    rules:\n{rules}\n",
    )
    engine = Engine.load(path)
    rng = np.random.default_rng(7)
    n = 200
    d = random_drawing(n, seed=5)
    for line in d.lines:
        known = rng.uniform(size=4) < 0.8
        line.attributes = LineAttributes(
            contrast=float(rng.choice([12.0, rng.uniform(0, 30)])) if known[0] else None,
            steepness=float(rng.uniform(0, 8)) if known[1] else None,
            straight=bool(rng.uniform() < 0.5) if known[2] else None,
            mos=float(rng.uniform(0, 10)) if known[3] else None,
        )
    result = engine.enhance(d)
    got = {(f.rule, dec.id) for dec in result.lines for f in dec.fired}
    seg = np.array([[ln.x1, ln.y1, ln.x2, ln.y2] for ln in d.lines])
    col = lambda name: np.array([np.nan if getattr(ln.attributes, name) is None else float(getattr(ln.attributes, name)) for ln in d.lines])  # noqa: E731
    env = {name: col(name) for name in ("contrast", "steepness", "straight", "mos")}
    env["length"] = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    env["direction"] = np.degrees(np.arctan2(seg[:, 3] - seg[:, 1], seg[:, 2] - seg[:, 0])) % 180
    env["MAXLEN"] = 40.0
    pairs = candidate_pairs(seg, 8.0)
    rel = pair_relations(seg, pairs)
    relations = RelationEnv(pairs[:, 0], n, {**rel, "other.length": env["length"][pairs[:, 1]]})
    want = set()
    for rule in engine.rule_base.rules:
        holds = np.broadcast_to(np.asarray(evaluate(rule.when, env, relations=relations), dtype=bool), (n,))
        want |= {(rule.id, d.lines[k].id) for k in np.flatnonzero(holds)}
    assert got == want
    assert len(want) > 300  # the conditions are not trivially false


def test_threads_with_engines_of_different_rule_bases(tmp_path):
    path = rule_base_file(
        tmp_path,
        """stages:
  - name: s
    rules:
      - {id: long, when: length > 30, then: [{set_probability: 0.9}]}
""",
    )
    engines = [Engine.load(default_rules_path("linesel-1992")), Engine.load(path)]
    drawings = [random_drawing(100, seed=s) for s in range(6)]
    want = {(e, i): engines[e].enhance(d).model_dump_json(exclude={"stages"}) for e in (0, 1) for i, d in enumerate(drawings)}
    got, errors = {}, []

    def work(e: int) -> None:
        try:
            for i, d in enumerate(drawings):
                got[(e, i)] = engines[e].enhance(d).model_dump_json(exclude={"stages"})
        except BaseException as error:  # surfaced below
            errors.append(error)

    threads = [threading.Thread(target=work, args=(e,)) for e in (0, 1, 0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and got == want


def test_non_finite_endpoints_name_the_line():
    engine = Engine.load(default_rules_path("linesel-1992"))
    with pytest.raises(ValidationError, match=r"x2\n  Input should be a finite number"):  # the contract refuses it
        drawing((0, 0, 10, 0), (0, 5, float("nan"), 5))
    # A line built without validation (as the detector builds them) is refused by the engine.
    bad = Line.model_construct(id=2, x1=0.0, y1=5.0, x2=float("nan"), y2=5.0, attributes=LineAttributes())
    d = LineDrawing.model_construct(width=0, height=0, lines=[drawing((0, 0, 10, 0)).lines[0], bad], provenance=None,
                                    noise_sigma=None, gradient_noise=None)
    with pytest.raises(EngineError, match=r"line 2: endpoints must be finite numbers"):
        engine.enhance(d)


def test_same_output_in_other_processes():
    # Nothing depends on hash order or on durable's dispatch: two interpreters with different
    # hash seeds give byte-identical results.
    import os
    import subprocess
    import sys

    code = (
        "import hashlib, numpy as np\n"
        "from hephaestos.engine.api import Engine, default_rules_path\n"
        "from hephaestos.models import Line, LineDrawing\n"
        "rng = np.random.default_rng(3)\n"
        "s = rng.uniform(0, 300, (300, 2)); a = np.radians(rng.choice([0.0, 90.0], 300) + rng.normal(0, 2, 300))\n"
        "l = rng.choice([8.0, 25.0, 40.0, 80.0], 300)\n"
        "d = LineDrawing(width=300, height=300, lines=[Line(id=k + 1, x1=x, y1=y, x2=x + m * np.cos(t), y2=y + m * np.sin(t))"
        " for k, (x, y, t, m) in enumerate(zip(s[:, 0], s[:, 1], a, l))])\n"
        "r = Engine.load(default_rules_path('linesel-1992')).enhance(d)\n"
        "print(hashlib.sha256(r.model_dump_json(exclude={'stages'}).encode()).hexdigest())\n"
    )
    out = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={**os.environ, "PYTHONHASHSEED": seed}).stdout
        for seed in ("1", "2")
    }
    assert len(out) == 1 and len(out.pop().strip()) == 64
