"""The API's routes, one module per kind: `read` (GET views and /metrics), `control`
(changes, with the token), `stream` (the WebSocket), `page` (the live page)."""
