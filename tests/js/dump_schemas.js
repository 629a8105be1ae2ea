// Prints the JSON schemas shipped by @foxglove/schemas as one JSON object {name: schema},
// keyed like "foxglove.SceneUpdate". Usage: node dump_schemas.js
"use strict";
const schemas = require("@foxglove/schemas/jsonschema");

const out = {};
for (const [key, schema] of Object.entries(schemas)) {
  out[key.replace(/^foxglove_/, "foxglove.")] = schema;
}
process.stdout.write(JSON.stringify(out) + "\n");
