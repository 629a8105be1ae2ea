// Prints the JSON schemas shipped by @foxglove/schemas as one JSON object {name: schema},
// keyed by title ("foxglove.SceneUpdate"). Usage: node dump_schemas.js
"use strict";
const schemas = require("@foxglove/schemas/jsonschema");

const out = {};
for (const [key, schema] of Object.entries(schemas)) {
  out[schema.title ?? key] = schema;
}
process.stdout.write(JSON.stringify(out) + "\n");
