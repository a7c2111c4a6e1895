"""The OpenAPI schema is complete: every operation has an id, a summary or description and an
example of every JSON request body and 2xx JSON response, every example validates against its
schema, and every 4xx is documented in the one error format.

The checks walk ``app.openapi()``, so they cover every route the app has, including ones added
later; a failure names the operation and what is missing.

An example counts where it is on the schema itself (``examples``/``example``, on the media type
or on the component) or where it can be composed from examples on every property, recursively
(as Swagger UI composes them): FastAPI drops ``null`` members from object examples
(fastapi/fastapi#5559), so a model with a required nullable field can only be exemplified
field by field.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import jsonschema_rs
import pytest
from fastapi import FastAPI
from pydantic import BaseModel, Field

from server.api.config import ApiSettings
from server.api.main import create_app

HTTP_METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")
_MISSING = object()
NULL_HINT = (
    " (FastAPI drops null members from object examples, fastapi/fastapi#5559: give such a model"
    " its examples field by field, as server/api/models.py does)"
)


def hint(errs: list[str]) -> str:
    return NULL_HINT if any("is a required property" in e for e in errs) else ""


@pytest.fixture(scope="module")
def spec() -> dict[str, Any]:
    return create_app(ApiSettings(run_jobs=False)).openapi()


def operations(spec: dict[str, Any]) -> Iterator[tuple[str, dict[str, Any]]]:
    for path, item in spec["paths"].items():
        for method, op in item.items():
            if method in HTTP_METHODS:
                yield f"{method.upper()} {path}", op


def resolve(spec: dict[str, Any], schema: Any) -> Any:
    while isinstance(schema, dict) and "$ref" in schema:
        ref = schema["$ref"]
        assert ref.startswith("#/"), f"external $ref {ref}"
        node: Any = spec
        for part in ref[2:].split("/"):
            node = node[part.replace("~1", "/").replace("~0", "~")]
        schema = node
    return schema


def validator(spec: dict[str, Any], schema: dict[str, Any]) -> Any:
    """A JSON Schema 2020-12 validator of ``schema`` whose ``#/components/...`` refs resolve."""
    root = {**schema, "components": spec.get("components", {})}
    return jsonschema_rs.Draft202012Validator(root, validate_formats=True)


def errors_of(spec: dict[str, Any], schema: dict[str, Any], instance: Any) -> list[str]:
    return [
        f"{'/'.join(map(str, e.instance_path)) or '(root)'}: {e.message}"
        for e in validator(spec, schema).iter_errors(instance)
    ]


def compose(spec: dict[str, Any], schema: Any, where: str, missing: list[str], seen=()) -> Any:
    """An example of ``schema``: its own, else built from its parts' (``_MISSING`` with the
    un-exemplified locations appended to ``missing``)."""
    if not isinstance(schema, dict):
        return _MISSING
    if schema.get("examples"):
        return schema["examples"][0]
    if "example" in schema:
        return schema["example"]
    if "$ref" in schema:
        ref = schema["$ref"]
        if ref in seen:  # a recursive model: an example must stop somewhere
            missing.append(f"{where} (recursive {ref})")
            return _MISSING
        name = ref.rsplit("/", 1)[-1]
        return compose(spec, resolve(spec, schema), f"{where}<{name}>", missing, (*seen, ref))
    if "const" in schema:
        return schema["const"]
    if schema.get("enum"):
        return schema["enum"][0]
    for key in ("anyOf", "oneOf"):
        if key in schema:
            branches = [b for b in schema[key] if b != {"type": "null"}]
            trial: list[str] = []
            for branch in branches:
                value = compose(spec, branch, where, trial, seen)
                if value is not _MISSING:
                    return value
            missing.extend(trial[:1] or [where])
            return _MISSING
    if "allOf" in schema and len(schema["allOf"]) == 1:
        return compose(spec, schema["allOf"][0], where, missing, seen)
    if schema.get("type") == "array" or "items" in schema:
        item = compose(spec, schema.get("items", {}), f"{where}[]", missing, seen)
        return _MISSING if item is _MISSING else [item]
    if schema.get("type") == "object" or "properties" in schema:
        if not schema.get("properties"):
            missing.append(f"{where} (a map: give the field an example)")
            return _MISSING
        out = {}
        for name, prop in schema["properties"].items():
            value = compose(spec, prop, f"{where}.{name}", missing, seen)
            if value is not _MISSING:
                out[name] = value
        return out if len(out) == len(schema["properties"]) else _MISSING
    missing.append(where or "(root)")
    return _MISSING


def media_examples(media: dict[str, Any]) -> list[tuple[str, Any]]:
    out = []
    if "example" in media:
        out.append(("example", media["example"]))
    for name, ex in (media.get("examples") or {}).items():
        if "value" in ex:
            out.append((f"examples.{name}", ex["value"]))
    return out


def schema_examples(node: Any, where: str) -> Iterator[tuple[str, dict[str, Any], Any]]:
    """(location, the schema it sits in, example) for every example in a schema tree."""
    if not isinstance(node, dict):
        return
    for i, ex in enumerate(node.get("examples") or []):
        yield f"{where}.examples[{i}]", node, ex
    if "example" in node:
        yield f"{where}.example", node, node["example"]
    for name, prop in (node.get("properties") or {}).items():
        yield from schema_examples(prop, f"{where}.{name}")
    for key in ("items", "additionalProperties", "not"):
        if isinstance(node.get(key), dict):
            yield from schema_examples(node[key], f"{where}.{key}")
    for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
        for i, sub in enumerate(node.get(key) or []):
            yield from schema_examples(sub, f"{where}.{key}[{i}]")


def json_media(content: dict[str, Any] | None) -> dict[str, Any] | None:
    for media_type, media in (content or {}).items():
        if media_type == "application/json" or media_type.endswith("+json"):
            return media
    return None


def id_problems(spec: dict[str, Any]) -> list[str]:
    problems = []
    ids: dict[str, str] = {}
    for label, op in operations(spec):
        if not op.get("operationId"):
            problems.append(f"{label}: no operationId")
        elif op["operationId"] in ids:
            problems.append(
                f"{label}: operationId {op['operationId']} also on {ids[op['operationId']]}"
            )
        else:
            ids[op["operationId"]] = label
        if not (op.get("summary") or "").strip() and not (op.get("description") or "").strip():
            problems.append(f"{label}: neither a summary nor a description")
    return problems


def example_problems(spec: dict[str, Any]) -> list[str]:
    problems = []
    for label, op in operations(spec):
        targets = []
        body = json_media((op.get("requestBody") or {}).get("content"))
        if body is not None:
            targets.append(("request body", body))
        for status, response in op.get("responses", {}).items():
            media = json_media(response.get("content"))
            if str(status).startswith("2") and media is not None:
                targets.append((f"{status} response", media))
        for what, media in targets:
            missing: list[str] = []
            if media_examples(media):
                continue
            value = compose(spec, media.get("schema", {}), "", missing)
            if value is _MISSING:
                problems.append(f"{label}: {what} has no example for {', '.join(missing)}")
            elif errs := errors_of(spec, media.get("schema", {}), value):
                problems.append(
                    f"{label}: {what}: its example (own or from its fields) is invalid: {errs}"
                    + hint(errs)
                )
    return problems


def validity_problems(spec: dict[str, Any]) -> list[str]:
    problems = []
    for name, component in spec.get("components", {}).get("schemas", {}).items():
        for where, schema, example in schema_examples(component, name):
            if errs := errors_of(spec, schema, example):
                problems.append(f"components.schemas.{where}: {errs}{hint(errs)}")
    for label, op in operations(spec):
        for param in op.get("parameters", []):
            param = resolve(spec, param)
            where = f"{label}: parameter {param['name']}"
            schema = param.get("schema", {})
            for w, sub, example in schema_examples(schema, where):
                if errs := errors_of(spec, sub, example):
                    problems.append(f"{w}: {errs}")
            for w, example in media_examples(param):
                if errs := errors_of(spec, schema, example):
                    problems.append(f"{where} {w}: {errs}")
        media_of = [("request body", (op.get("requestBody") or {}).get("content") or {})]
        media_of += [(f"{s} response", r.get("content") or {}) for s, r in op["responses"].items()]
        for what, content in media_of:
            for media_type, media in content.items():
                schema = media.get("schema", {})
                for w, example in media_examples(media):
                    if media_type.startswith("application/json") and (
                        errs := errors_of(spec, schema, example)
                    ):
                        problems.append(f"{label}: {what} {media_type} {w}: {errs}")
                for w, sub, example in schema_examples(schema, f"{label}: {what}"):
                    if errs := errors_of(spec, sub, example):
                        problems.append(f"{w}: {errs}")
    return problems


def error_format_problems(spec: dict[str, Any]) -> list[str]:
    """Errors are ``{"error": {"code", "message", "detail"}}``; FastAPI's own 422 model
    (``{"detail": [...]}``), which it adds to a route that does not document its 422, is never
    what the app answers."""
    sample = {"error": {"code": "not_found", "message": "no bag with id 9", "detail": None}}
    problems = []
    for label, op in operations(spec):
        for status, response in op.get("responses", {}).items():
            if not str(status).startswith("4"):
                continue
            media = json_media(response.get("content"))
            if media is None:
                problems.append(f"{label}: {status} has no JSON content")
                continue
            schema = media.get("schema", {})
            if errors_of(spec, schema, sample) or not errors_of(spec, schema, {"detail": []}):
                problems.append(
                    f"{label}: {status} is not the error format (errors.responses({status}))"
                )
    return problems


class Bare(BaseModel):
    n: int


class NullDropped(BaseModel):  # FastAPI writes its example as {"n": 1}: "gone" is missing
    model_config = {"json_schema_extra": {"examples": [{"n": 1, "gone": None}]}}
    n: int
    gone: int | None


class Wrong(BaseModel):
    n: int = Field(examples=["one"])


def test_every_operation_has_an_id_and_a_summary_or_description(spec) -> None:
    problems = id_problems(spec)
    assert not problems, "\n".join(problems)


def test_every_json_body_and_success_response_has_an_example(spec) -> None:
    problems = example_problems(spec)
    assert not problems, "\n".join(problems)


def test_every_example_validates_against_its_schema(spec) -> None:
    problems = validity_problems(spec)
    assert not problems, "\n".join(problems)


def test_every_4xx_is_documented_in_the_one_error_format(spec) -> None:
    problems = error_format_problems(spec)
    assert not problems, "\n".join(problems)


def test_the_checks_find_what_they_look_for() -> None:
    """The checks above are not vacuous: on a small app with the usual mistakes they name the
    operation and what is wrong."""
    app = FastAPI()

    @app.post("/bare", response_model=NullDropped)
    def bare(body: Bare) -> Any: ...

    @app.get("/wrong/{id}", response_model=Wrong, summary="Wrong")
    def wrong(id: int) -> Any: ...

    toy = app.openapi()
    for op in toy["paths"]["/bare"].values():
        op.pop("summary")
        op.pop("operationId")
    assert id_problems(toy) == [
        "POST /bare: no operationId",
        "POST /bare: neither a summary nor a description",
    ]
    found = example_problems(toy)
    assert "POST /bare: request body has no example for <Bare>.n" in found
    assert any(p.startswith("POST /bare: 200 response: its example") and "gone" in p for p in found)
    found = validity_problems(toy)
    assert any(p.startswith("components.schemas.NullDropped.examples[0]") for p in found)
    assert any(p.startswith("components.schemas.Wrong.n.examples[0]") for p in found)
    assert error_format_problems(toy) == [
        "POST /bare: 422 is not the error format (errors.responses(422))",
        "GET /wrong/{id}: 422 is not the error format (errors.responses(422))",
    ]
