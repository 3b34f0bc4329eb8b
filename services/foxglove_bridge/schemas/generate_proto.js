// Regenerates foxglove/<Name>.proto from the published npm package @foxglove/schemas with the
// package's own generator (dist/internal/generateProto.js). The package (2.1.0) ships the schema
// definitions and the generator, not the .proto files. Run from the unpacked package:
//   cd /tmp && npm pack @foxglove/schemas@2.1.0 && tar xzf foxglove-schemas-2.1.0.tgz
//   cd package && node <repo>/services/foxglove_bridge/schemas/generate_proto.js OUT_DIR
// then copy the files listed in SOURCE.txt from OUT_DIR into schemas/foxglove/.
const fs = require("fs");
const path = require("path");
const pkg = process.cwd();
const { foxgloveMessageSchemas, foxgloveEnumSchemas } = require(path.join(pkg, "dist/internal/schemas.js"));
const { generateProto } = require(path.join(pkg, "dist/internal/generateProto.js"));
const out = process.argv[2];
for (const schema of Object.values(foxgloveMessageSchemas)) {
  if (schema.protoEquivalent != undefined) continue;  // Duration, Time: google.protobuf's
  const enums = Object.values(foxgloveEnumSchemas).filter((e) => e.parentSchemaName === schema.name);
  fs.writeFileSync(path.join(out, `${schema.name}.proto`), generateProto(schema, enums));
}
