// Validate glTF files with the Khronos glTF-Validator (npm "gltf-validator"); print one JSON report per line.
// Usage: node validate_gltf.mjs FILE...   (run from anywhere inside the repository: node_modules is at its root)
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

for (const path of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(await readFile(path)), {
    maxIssues: 0,
    writeTimestamp: false,
  });
  console.log(JSON.stringify({ path, issues: report.issues, info: report.info }));
}
