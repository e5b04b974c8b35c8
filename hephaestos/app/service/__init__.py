"""The HTTP service: FastAPI routes over the engine, the detector and the rule language.

One router per resource: ``rules`` (``GET /rules``, ``GET /rules/{name}``,
``POST /rules/lint``), ``rule_versions`` (``PUT /rules/{name}``, its versions
and restore, over ``catalogue`` and ``live_rules``), ``detect`` (``POST /detect``),
``enhance`` (``POST /enhance``, ``POST /enhance/image``), ``hypotheses``,
``cameras``, and ``GET /health``; ``auth`` guards the routes that write, ``ui``
serves the experts' page and ``/docs``, ``workers`` runs it all. The
request and response models are the data contract (:mod:`hephaestos.models`)
and :mod:`~hephaestos.app.service.schemas`; the engines and the database
come from the dependencies in :mod:`~hephaestos.app.service.deps`. Start
it with ``hephaestos serve`` or ``uvicorn`` on :func:`create_app`.
"""

from __future__ import annotations

from hephaestos.app.service.app import create_app
from hephaestos.app.service.catalogue import RuleCatalogue
from hephaestos.app.service.deps import get_catalogue, get_database_path

__all__ = ["create_app", "RuleCatalogue", "get_catalogue", "get_database_path"]
