// The headless-Chromium harness of the render scripts (render-normals.js, render-colors.js): serves a
// page, three.js (from .tools/node), scripts/render-views.mjs (as /views.js) and the given files on a
// loopback HTTP server, opens the page in the system chromium (WebGL2 on SwiftShader) and resolves
// with the object the page's `main()` returns (a rejection of main() or no answer within the
// timeout resolves as {error}). The page's module script is `body`, which must define
// `async function main()`; `config` is visible to it as the constant `config`.
const fs = require('fs');
const http = require('http');
const os = require('os');
const path = require('path');
const { spawn } = require('child_process');

const root = path.join(__dirname, '..');
const three = path.join(root, '.tools', 'node', 'node_modules', 'three');

function page(body, config) {
  return `<!doctype html><html><body>
<script type="importmap">{"imports": {"three": "/three/build/three.module.js"}}</script>
<script type="module">
const config = ${JSON.stringify(config)};
${body}
main().then((r) => fetch('/done', { method: 'POST', body: JSON.stringify(r) }),
            (e) => fetch('/done', { method: 'POST', body: JSON.stringify({ error: String(e && e.stack || e) }) }));
</script></body></html>`;
}

// files: URL path -> [bytes, content type]. name: a prefix for the browser profile's directory.
function renderPage({ name, body, config = {}, files = {}, timeoutMs = 180000 }) {
  const served = { ...files, '/page.html': [page(body, config), 'text/html'],
                   '/views.js': [fs.readFileSync(path.join(__dirname, 'render-views.mjs')), 'text/javascript'] };
  return new Promise((resolve) => {
    let browser = null;
    let running = false;
    let result = null;
    const profile = fs.mkdtempSync(path.join(os.tmpdir(), `${name}-`));
    // The profile is removed once chromium has exited (and its children, which follow it, a moment later).
    let removing = false;
    const removeProfile = () => {
      if (removing) return;
      removing = true;
      fs.rm(profile, { recursive: true, force: true, maxRetries: 5 }, () => resolve(result));
    };
    const finish = (r) => {
      if (result) return;
      result = r;
      clearTimeout(timer);
      server.close();
      if (!running) { setTimeout(removeProfile, 200); return; }
      browser.kill('SIGKILL');
    };
    const timer = setTimeout(() => finish({ error: `no answer from the page within ${timeoutMs / 1000} s` }), timeoutMs);
    const server = http.createServer((req, res) => {
      if (req.method === 'POST' && req.url === '/done') {
        let text = '';
        req.on('data', (c) => { text += c; });
        req.on('end', () => { res.end('ok'); finish(JSON.parse(text)); });
        return;
      }
      let file = served[req.url];
      if (!file && req.url.startsWith('/three/')) {
        const p = path.join(three, path.normalize(req.url.slice('/three/'.length)));
        if (p.startsWith(three) && fs.existsSync(p)) file = [fs.readFileSync(p), 'text/javascript'];
      }
      if (!file) { res.statusCode = 404; res.end(); return; }
      res.setHeader('Content-Type', file[1]);
      res.end(file[0]);
    });
    server.listen(0, '127.0.0.1', () => {
      const url = `http://127.0.0.1:${server.address().port}/page.html`;
      browser = spawn('chromium', ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
                                   '--disable-gpu-sandbox', `--user-data-dir=${profile}`, url], { stdio: 'ignore' });
      running = true;
      browser.on('error', (e) => { running = false; finish({ error: `chromium: ${e.message} (scripts/install-deps.sh installs it)` }); });
      browser.on('exit', (code, signal) => {
        running = false;
        if (!result) finish({ error: `chromium exited (${code ?? signal}) before the page answered` });
        else setTimeout(removeProfile, 200);
      });
    });
  });
}

// A file of the command line to serve: [its bytes, content type by extension].
function served(file) {
  const types = { '.glb': 'model/gltf-binary', '.png': 'image/png' };
  return [fs.readFileSync(file), types[path.extname(file)] || 'application/octet-stream'];
}

module.exports = { renderPage, served };
