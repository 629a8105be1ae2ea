"""The HTTP API (FastAPI): `create_app(backend, hub, ApiSecurity(...))` in `api.app`.

views: the frozen values a `Backend` (api.backend) returns; models: their pydantic mirrors;
routes/: read, control, stream, page; security: token, Host and Origin allow-lists, body
limit; middleware: those checks in front of every route; errors: 400/422 bodies;
prometheus: the /metrics text; hub: fan-out of tick messages to WebSocket clients.
"""
