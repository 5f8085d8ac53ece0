// Validates glTF/GLB files with the Khronos glTF validator; exits 1 if any file has an error or a
// warning (a result must have neither: docs/FORMAT.md §7.1).
// Usage: node scripts/validate-gltf.js FILE...   (external resources resolved next to each file)
const fs = require('fs');
const path = require('path');
const validator = require(path.join(__dirname, '..', '.tools', 'node', 'node_modules', 'gltf-validator'));

async function validate(file) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)),
                  (err, data) => (err ? reject(err.toString()) : resolve(new Uint8Array(data))));
    }),
  });
  const issues = report.issues;
  console.log(`${file}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ` +
              `${issues.numInfos} infos, ${issues.numHints} hints`);
  for (const m of issues.messages) {
    if (m.severity <= 1) console.log(`  [${m.severity === 0 ? 'error' : 'warning'}] ${m.code}: ${m.message} ${m.pointer || ''}`);
  }
  return issues.numErrors + issues.numWarnings;
}

(async () => {
  let issues = 0;
  for (const f of process.argv.slice(2)) issues += await validate(f);
  process.exit(issues > 0 ? 1 : 0);
})().catch((e) => {
  console.error(e);
  process.exit(2);
});
