// A small JSON-schema check (type, properties, items): every key of a message is declared by its
// schema with the right type; with `all`, every declared property is present too.
export function check(value, schema, path = "$", all = false) {
  const types = Array.isArray(schema.type) ? schema.type : schema.type ? [schema.type] : [];
  const kind =
    value === null ? "null" : Array.isArray(value) ? "array" : Number.isInteger(value) ? "integer" : typeof value;
  const ok = types.length === 0 || types.includes(kind) || (kind === "integer" && types.includes("number"));
  if (!ok) throw new Error(`${path}: is ${kind}, the schema says ${types.join("|")}`);
  if (kind === "object" && schema.properties) {
    for (const [k, v] of Object.entries(value)) {
      if (!(k in schema.properties)) throw new Error(`${path}.${k}: not in the schema`);
      check(v, schema.properties[k], `${path}.${k}`, all);
    }
    if (all) {
      for (const k of Object.keys(schema.properties)) {
        if (!(k in value)) throw new Error(`${path}.${k}: missing`);
      }
    }
  }
  if (kind === "array" && schema.items) value.forEach((v, i) => check(v, schema.items, `${path}[${i}]`, all));
}
