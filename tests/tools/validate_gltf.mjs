// Validates GLB/glTF files with the Khronos glTF-Validator.
//   node tests/tools/validate_gltf.mjs FILE...   exit 0 only when no file has an error
// Also importable: `validateGlb(bytes)` resolves to the validator's report
// ({ issues: { numErrors, numWarnings, messages: [...] }, ... }).
import { readFile } from 'node:fs/promises';
import { fileURLToPath } from 'node:url';
import validator from 'gltf-validator';

export async function validateGlb(bytes, uri = 'input.glb') {
  return validator.validateBytes(new Uint8Array(bytes), {
    uri,
    maxIssues: 100,
    // A self-contained file must not ask for anything outside it.
    externalResourceFunction: (name) => Promise.reject(new Error(`external resource ${name}`)),
  });
}

function describe(report) {
  return report.issues.messages
    .map(
      (m) =>
        `  ${['error', 'warning', 'info', 'hint'][m.severity]} ${m.code} ${m.pointer ?? ''}: ${m.message}`,
    )
    .join('\n');
}

if (process.argv[1] && fileURLToPath(import.meta.url) === process.argv[1]) {
  const files = process.argv.slice(2);
  if (files.length === 0) {
    console.error('usage: node validate_gltf.mjs FILE.glb...');
    process.exit(2);
  }
  let failed = false;
  for (const file of files) {
    try {
      const report = await validateGlb(await readFile(file), file);
      const { numErrors, numWarnings } = report.issues;
      console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings`);
      if (report.issues.messages.length) console.log(describe(report));
      if (numErrors > 0) failed = true;
    } catch (error) {
      console.log(`${file}: cannot validate: ${error}`);
      failed = true;
    }
  }
  process.exit(failed ? 1 : 0);
}
