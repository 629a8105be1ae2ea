"""How the API answers errors: a DclError is a 400 with its one-line message; a request that
does not match the schema is a 422 listing where and why, never echoing the input (which
may be huge, or hold NaN that JSON cannot encode)."""

from __future__ import annotations

from fastapi import FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from dcl_gcs.errors import DclError

MAX_LOC_CHARS = 64
MAX_MSG_CHARS = 300
MAX_PROBLEMS = 20


def _loc(part: object) -> str | int:
    if isinstance(part, int) and not isinstance(part, bool):
        return part
    return str(part)[:MAX_LOC_CHARS]


def problems(exc: RequestValidationError) -> list[dict[str, object]]:
    """Location, message and type of each error (the first MAX_PROBLEMS), nothing else."""
    out: list[dict[str, object]] = []
    for err in exc.errors()[:MAX_PROBLEMS]:
        out.append(
            {
                "loc": [_loc(p) for p in err.get("loc", ())],
                "msg": str(err.get("msg", ""))[:MAX_MSG_CHARS],
                "type": str(err.get("type", ""))[:MAX_LOC_CHARS],
            }
        )
    return out


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    if not isinstance(exc, RequestValidationError):  # registered for that type only
        raise exc
    return JSONResponse(
        {"detail": problems(exc)}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT
    )


async def _dcl_error(request: Request, exc: Exception) -> JSONResponse:
    return JSONResponse({"detail": str(exc)}, status_code=status.HTTP_400_BAD_REQUEST)


def install(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(DclError, _dcl_error)
