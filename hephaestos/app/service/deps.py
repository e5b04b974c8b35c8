"""Dependencies of the routes: the rule catalogue, the domain database (tests swap them), JSON bodies.

The first two read what :func:`~hephaestos.app.service.create_app` put on ``app.state``;
override one with ``app.dependency_overrides[get_catalogue] = ...``.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import TypeVar

from fastapi import Request
from pydantic import BaseModel, ValidationError

from hephaestos.app.service.catalogue import RuleCatalogue
from hephaestos.app.service.errors import ServiceError, invalid_body

__all__ = ["get_catalogue", "get_database_path", "open_database", "parameter_set_overrides", "without_path",
           "json_body", "json_body_doc", "JSON_BODY_MODELS"]

M = TypeVar("M", bound=BaseModel)

#: The models of the routes' :func:`json_body` bodies, for the OpenAPI schema's components.
JSON_BODY_MODELS: list[type[BaseModel]] = []


# async: FastAPI runs a plain function dependency in a worker thread, a round trip per request for a read.
async def get_catalogue(request: Request) -> RuleCatalogue:
    """The app's rule bases and their cached engines."""
    return request.app.state.catalogue


async def get_database_path(request: Request) -> Path | None:
    """The domain database file the app was given (None: it has none)."""
    return request.app.state.db_path


def open_database(db_path: Path | None, field: str):
    """The domain database at ``db_path``, opened; S103 naming ``field`` when the service has none."""
    from hephaestos.domain_db import DomainDB

    if db_path is None or not db_path.is_file():
        where = f" ({db_path.name})" if db_path is not None else ""  # no server path in answers
        message = f"the service has no domain database{where}; create it with `hephaestos db init` and restart"
        raise ServiceError.at_field(422, "S103", message, field)
    return DomainDB(db_path)


def without_path(message: str, path: Path) -> str:
    """``message`` with the database's path given as its file name: no answer names a server path."""
    return message.replace(str(path), path.name)


def parameter_set_overrides(db_path: Path | None, name: str, rule_base: str, *, field: str) -> dict[str, object]:
    """The values of rule-parameter set ``name`` of the domain database, as overrides of ``rule_base``.

    A number with a unit becomes ``"<number><unit>"``, so that the checker converts (mm) or refuses
    (a unit the parameter does not have) it; other values go as they are.

    Raises
    ------
    ServiceError
        S103 (no database file), S102 (no such set: 404; a set for another rule base: 422).
    """
    from hephaestos.domain_db import RecordNotFound

    with open_database(db_path, field) as db:
        try:
            record = db.rule_parameter_set(name)
        except RecordNotFound as exc:
            raise ServiceError.at_field(404, "S102", without_path(str(exc.args[0]), db.path), field) from None
    if record.rule_base != rule_base:
        message = f"rule-parameter set '{name}' is for rule base '{record.rule_base}', not '{rule_base}'"
        raise ServiceError.at_field(422, "S102", message, field)
    return {p.name: _with_unit(p.value, p.unit) for p in record.parameters}


def _with_unit(value: object, unit: str) -> object:
    """``50, "px"`` -> ``"50px"``; expressions, booleans and unitless numbers as they are."""
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return f"{value}{unit}" if unit and is_number else value


def json_body(model: type[M]) -> Callable[[Request], Awaitable[M]]:
    """A dependency: the request's JSON body as ``model``, validated by pydantic's JSON parser in one pass.

    FastAPI's own body parameter parses the JSON into Python objects and validates those, which
    for a drawing of hundreds of lines costs twice as much, in the one process that answers
    every request. Errors are answered as FastAPI's are (:func:`~.errors.invalid_body`: 422,
    located under ``body``). Document the route with :func:`json_body_doc`.
    """

    async def parse(request: Request) -> M:
        try:
            return model.model_validate_json(await request.body())
        except ValidationError as exc:
            raise invalid_body(exc) from None

    return parse


def json_body_doc(model: type[BaseModel]) -> dict:
    """The OpenAPI request body of a :func:`json_body` route (``openapi_extra``), ``model`` in the components."""
    JSON_BODY_MODELS.append(model)
    schema = {"$ref": f"#/components/schemas/{model.__name__}"}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": schema}}}}
