"""The durable_rules host: named actions, one session per stage pass, no background dispatcher.

What durable_rules does and lacks is in ``docs/engine.md`` ("How durable_rules
is used"); this is how the engine lives with it. One session (``sid``) per
drawing and stage pass, ``delete_state`` after. Facts go in as one batch (one JSON text) through the
ruleset's native ``assert_facts``; the Python wrapper would raise
MessageNotHandledException for a batch in which some fact matched no rule
(most lines fire nothing in most stages) before running the actions of the
others. The actions then run synchronously in the caller's thread
(the native calls of durable's ``do_actions``, made by :meth:`RuleHost._do_actions`
without durable's per-action Python objects); the engine's Host starts no background dispatcher, so no
action of a session runs after its session returned. A sentinel fact
asserted last must reach its own rule: the session returns only when it has,
and raises otherwise. Exceptions inside actions are caught, kept and raised
to the caller after the session. durable's native calls (sessions, ruleset
registration) are serialised by one process-wide lock: its engine keeps
process-wide tables and is not documented as thread-safe; the numpy work of
concurrent calls runs outside the lock.

Every JSON text durable_rules parses (rulesets, facts, session state) is
written by :func:`hephaestos.engine.durable_json.dumps`: durable's C parser
misreads numbers such as ``1e-05`` (a value of a line attribute or a rule
constant) and can crash the process on them, so durable's own module is made
to write them the same way.
"""

from __future__ import annotations

import itertools
import threading
from dataclasses import dataclass, field

import durable_rules_engine
from durable import engine as durable_engine
from pydantic_core import from_json

from hephaestos.engine import durable_json
from hephaestos.engine.compiler import ACTION_PREFIX, END_ACTION, SENTINEL_KIND
from hephaestos.engine.runtime.errors import EngineError

__all__ = ["RuleHost"]


@dataclass
class _Session:
    """What one durable_rules session collected."""

    activations: dict[str, list] = field(default_factory=dict)
    ended: bool = False
    errors: list[BaseException] = field(default_factory=list)


# durable.engine serialises rulesets and state with its module's ``json``: give it ours.
durable_engine.json = durable_json


class RuleHost(durable_engine.Host):
    """A durable_rules Host for one engine: named actions, sessions by ``sid``, no background dispatcher.

    durable's Host starts two timer threads that poll every ruleset for
    pending actions and run them; with those, ``assert_facts`` may return
    before every action ran. Ours starts none: every action runs inside
    :meth:`run_session`, in the calling thread.
    """

    _sids = itertools.count(1)
    #: One lock for every host in the process: durable_rules' native engine keeps its rulesets
    #: and sessions in process-wide tables, and nothing says it may be entered from two threads.
    lock = threading.RLock()

    def __init__(self) -> None:
        self._sessions: dict[str, _Session] = {}
        self._runs: dict[str, dict[str, str]] = {}  # ruleset name -> rule name -> its run name
        super().__init__()

    def register_rulesets(self, ruleset_definitions):
        """durable's ``register_rulesets``, under the process-wide lock; remembers each rule's ``run``."""
        # Read before durable takes "run" out of the definitions.
        runs = {name: {rule: body.get("run") for rule, body in rules.items() if isinstance(body, dict)}
                for name, rules in ruleset_definitions.items() if isinstance(rules, dict)}
        with self.lock:
            registered = super().register_rulesets(ruleset_definitions)
            self._runs.update(runs)
            return registered

    def _run(self) -> None:  # durable's dispatcher threads: not started (see the class docstring)
        pass

    def get_action(self, action_name: str):
        """The function durable calls for ``run: action_name``."""
        if action_name == END_ACTION:
            return self._end
        if action_name.startswith(ACTION_PREFIX):
            key = action_name[len(ACTION_PREFIX) :]
            return lambda c: self._collect(c, key)
        raise EngineError(f"no action called {action_name!r}")

    def _session(self, c) -> _Session:
        return self._sessions[c.s.sid]

    def _collect(self, c, key: str) -> None:
        try:
            matches = c.m if isinstance(c.m, list) else [c.m]
            self._take(self._session(c), key, [match._d for match in matches])
        except BaseException as error:  # durable would swallow it: keep it for the caller
            self._sessions[c.s.sid].errors.append(error)

    def _end(self, c) -> None:
        try:
            self._session(c).ended = True
        except BaseException as error:
            self._sessions[c.s.sid].errors.append(error)

    @staticmethod
    def _take(session: _Session, key: str, facts: list[dict]) -> None:
        """Collect the activations of rule ``key`` on ``facts``."""
        got = session.activations.setdefault(key, [])
        for fact in facts:
            if "k" in fact:  # an item: expected relation, hypothesis or blob (its row)
                got.append(fact["k"])
            else:
                got.append(fact["lid"] if "lid" in fact else (fact["a_lid"], fact["b_lid"]))

    def _dispatch(self, session: _Session, run: str | None, message) -> None:
        """Run the action ``run`` of a rule on its matched facts, as durable's Closure unwraps them (``c.m``)."""
        try:
            if run == END_ACTION:
                session.ended = True
                return
            if run is None or not run.startswith(ACTION_PREFIX):
                raise EngineError(f"no action called {run!r}")
            if isinstance(message, dict):
                facts = [message["m"]]
            else:
                facts = [one["m"] if "m" in one and len(one) == 1 else one for one in message]
            self._take(session, run[len(ACTION_PREFIX) :], facts)
        except BaseException as error:  # keep it for the caller, as from durable's own dispatch
            session.errors.append(error)

    def _do_actions(self, ruleset, runs: dict[str, str], state_handle, session: _Session):
        """durable's ``Ruleset.do_actions`` for our actions; the error it would report, or None.

        The same native calls in the same order (start, then update_state and complete_and_start
        after each action, abandon on a failure), without the Closure, Content and Promise objects
        durable's Python layer makes for every action and matched fact. Our actions never change
        the session state, so the state written back is the one read, encoded once. The messages
        (every matched fact, of which only the line ids or item rows are read) are parsed by
        pydantic's JSON reader, which reads the same values as ``json.loads`` in less time.
        """
        handle = ruleset._handle
        try:
            started = durable_rules_engine.start_action_for_state(handle, state_handle)
            if not started:
                return None
            state = durable_json.dumps(durable_json.loads(started[0]), ensure_ascii=False)
            message = from_json(started[1])
        except BaseException as error:
            return error
        while True:
            try:
                rule, matched = next(iter(message.items()))
            except BaseException as error:  # no action in the message: durable would fail on it too
                return error
            self._dispatch(session, runs.get(rule), matched)
            try:
                durable_rules_engine.update_state(handle, state)
                following = durable_rules_engine.complete_and_start_action(handle, state_handle)
                if not following:
                    return None
                message = from_json(following)
            except BaseException as error:
                try:
                    durable_rules_engine.abandon_action(handle, state_handle)
                except BaseException as failure:
                    return failure
                return error

    def new_sid(self) -> str:
        """A session id not used before in this process (facts written ahead carry it)."""
        return f"s{next(self._sids)}"

    def run_session(self, ruleset_name: str, facts: list[dict | str], sid: str | None = None) -> dict[str, list]:
        """Assert ``facts`` in a new session, run every action, delete the session.

        A fact is a dict (it is given the session's ``sid``) or the JSON text of one already
        written for session ``sid`` (:func:`~hephaestos.engine.runtime.facts.rows_as_facts`).
        Returns ``{rule key: [lid or (a_lid, b_lid), ...]}``. Raises the first
        exception an action raised, or EngineError when the sentinel did not
        reach its rule (an action was lost).
        """
        sid = sid or self.new_sid()
        texts = []
        for fact in facts:
            if isinstance(fact, dict):
                fact["sid"] = sid
                fact = durable_json.dumps(fact)
            texts.append(fact)
        texts.append(durable_json.dumps({"t": SENTINEL_KIND, "sid": sid}))
        session = _Session()
        with self.lock:
            ruleset = self.get_ruleset(ruleset_name)
            self._sessions[sid] = session
            outcome: list = []
            try:
                result = durable_rules_engine.assert_facts(ruleset._handle, "[" + ", ".join(texts) + "]")
                if ruleset_name in self._runs:
                    outcome.append(self._do_actions(ruleset, self._runs[ruleset_name], result[1], session))
                else:  # a ruleset durable loaded by itself: its own dispatch
                    ruleset.do_actions(result[1], lambda error, state: outcome.append(error))
            finally:
                del self._sessions[sid]
                ruleset.delete_state(sid)
        if session.errors:
            raise session.errors[0]
        if outcome and outcome[0] is not None:
            raise EngineError(f"durable_rules failed in ruleset {ruleset_name}: {outcome[0]}")
        if not session.ended:
            raise EngineError(f"durable_rules did not run every action of session {sid} in ruleset {ruleset_name}")
        return session.activations
