// Renders a bake's result.glb with three.js in headless Chromium beside its high-resolution source
// and compares view-space normals (MeshNormalMaterial) from six views over the pixels both cover:
// the RMS normal error of the result with its own normal map (its material's normalTexture, the
// tangent frame of its NORMAL and TANGENT) against the same mesh without it. Fails unless the map
// lowers the error to at most 0.9 of the bare mesh's (docs/FORMAT.md §4, §7.1).
// With --flip-y the map is rendered with its green channel flipped (the other bitangent convention),
// a control: it passes only when the render works and the ratio then exceeds 0.9, so that the check
// is shown to be able to fail.
// With OBJECT.png (the texture.png of the same bake with --normal-space object, the same atlas) the
// result is also rendered with that map as three.js's ObjectSpaceNormalMap, and the tangent-space
// map's error must be within 5 % of it.
// Usage: node scripts/render-normals.js [--flip-y] RESULT.glb HIGH.glb [OBJECT.png]   (three from
// .tools/node, the system chromium)
const fs = require('fs');
const http = require('http');
const path = require('path');
const { spawn } = require('child_process');

const root = path.join(__dirname, '..');
const three = path.join(root, '.tools', 'node', 'node_modules', 'three');
const args = process.argv.slice(2);
const flipY = args[0] === '--flip-y';
const [resultGlb, highGlb, objectPng] = flipY ? args.slice(1) : args;
const kObjectTolerance = 0.05;
const kMaxRatio = 0.9;

const page = `<!doctype html><html><body>
<script type="importmap">{"imports": {"three": "/three/build/three.module.js"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from '/three/examples/jsm/loaders/GLTFLoader.js';
const N = 256;
async function main() {
  const loader = new GLTFLoader();
  const [low, high] = await Promise.all([loader.loadAsync('/low.glb'), loader.loadAsync('/high.glb')]);
  const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.setSize(N, N);
  renderer.setClearColor(0x000000, 0);
  document.body.appendChild(renderer.domElement);
  // The result's normal map as its material holds it (GLTFLoader: normalTexture, normalScale).
  let map = null, scale = new THREE.Vector2(1, 1), tangents = true;
  low.scene.traverse((o) => {
    if (o.isMesh && o.material.normalMap) { map = o.material.normalMap; scale = o.material.normalScale.clone(); if (${flipY}) scale.y = -scale.y; }
    if (o.isMesh && !o.geometry.attributes.tangent) tangents = false;
  });
  if (!map) throw new Error('result.glb has no normalTexture');
  if (!tangents) throw new Error('result.glb has a mesh without TANGENT');
  const withMap = new THREE.MeshNormalMaterial({ normalMap: map, normalScale: scale });
  // The object-space map of the same atlas (--normal-space object), set up by hand: no glTF slot.
  let objectMap = null;
  if (${objectPng ? 'true' : 'false'}) {
    const tex = await new THREE.TextureLoader().loadAsync('/object.png');
    tex.flipY = false;
    tex.colorSpace = THREE.NoColorSpace;
    tex.minFilter = tex.magFilter = THREE.LinearFilter;
    tex.generateMipmaps = false;
    tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
    objectMap = new THREE.MeshNormalMaterial({ normalMap: tex, normalMapType: THREE.ObjectSpaceNormalMap });
  }
  const bare = new THREE.MeshNormalMaterial();
  const plain = new THREE.MeshNormalMaterial();
  const box = new THREE.Box3().setFromObject(high.scene);
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  const r = sphere.radius * 1.05;
  const camera = new THREE.OrthographicCamera(-r, r, r, -r, 0.01, 10 * r);
  const dirs = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]];
  function render(scene, material) {
    scene.traverse((o) => { if (o.isMesh) o.material = material; });
    renderer.render(scene, camera);
    const px = new Uint8Array(N * N * 4);
    const gl = renderer.getContext();
    gl.readPixels(0, 0, N, N, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return px;
  }
  let sumWith = 0, sumBare = 0, sumObject = 0, count = 0;
  for (const d of dirs) {
    camera.position.copy(sphere.center).add(new THREE.Vector3(...d).multiplyScalar(3 * r));
    camera.up.set(d[1] !== 0 ? 1 : 0, d[1] !== 0 ? 0 : 1, 0);
    camera.lookAt(sphere.center);
    camera.updateMatrixWorld();
    const h = render(high.scene, plain), a = render(low.scene, withMap), b = render(low.scene, bare);
    const o = objectMap ? render(low.scene, objectMap) : a;
    for (let i = 0; i < N * N * 4; i += 4) {
      if (h[i + 3] < 255 || a[i + 3] < 255 || b[i + 3] < 255 || o[i + 3] < 255) continue;
      let ea = 0, eb = 0, eo = 0;
      for (let k = 0; k < 3; ++k) {
        const t = h[i + k] / 255 * 2 - 1;
        ea += (a[i + k] / 255 * 2 - 1 - t) ** 2;
        eb += (b[i + k] / 255 * 2 - 1 - t) ** 2;
        eo += (o[i + k] / 255 * 2 - 1 - t) ** 2;
      }
      sumWith += ea; sumBare += eb; sumObject += eo; ++count;
    }
  }
  return { pixels: count, rms_with_map: Math.sqrt(sumWith / count), rms_without_map: Math.sqrt(sumBare / count),
           rms_object_map: objectMap ? Math.sqrt(sumObject / count) : null,
           renderer: renderer.getContext().getParameter(renderer.getContext().VERSION) };
}
main().then((r) => fetch('/done', { method: 'POST', body: JSON.stringify(r) }),
            (e) => fetch('/done', { method: 'POST', body: JSON.stringify({ error: String(e && e.stack || e) }) }));
</script></body></html>`;

const files = { '/page.html': [page, 'text/html'], '/low.glb': [fs.readFileSync(resultGlb), 'model/gltf-binary'],
                '/high.glb': [fs.readFileSync(highGlb), 'model/gltf-binary'] };
if (objectPng) files['/object.png'] = [fs.readFileSync(objectPng), 'image/png'];
let browser = null;
const timer = setTimeout(() => finish({ error: 'no answer from the page within 180 s' }), 180000);
function finish(r) {
  clearTimeout(timer);
  if (browser) browser.kill('SIGKILL');
  server.close();
  if (r.error) {
    console.log(`render-normals: FAILED: ${r.error}`);
    process.exit(1);
  }
  const ratio = r.rms_with_map / r.rms_without_map;
  console.log(`render-normals: ${r.pixels} pixels (${r.renderer}): RMS normal error with the map ` +
              `${r.rms_with_map.toFixed(5)}, without ${r.rms_without_map.toFixed(5)}, ratio ${ratio.toFixed(3)} ` +
              `(bound ${kMaxRatio})`);
  let pass = r.pixels > 1000 && (flipY ? ratio > kMaxRatio : ratio <= kMaxRatio);
  if (r.rms_object_map !== null) {
    const rel = r.rms_with_map / r.rms_object_map - 1;
    console.log(`render-normals: the object-space map (ObjectSpaceNormalMap): ${r.rms_object_map.toFixed(5)}; ` +
                `the tangent-space map is ${(100 * rel).toFixed(1)} % off it (bound ${100 * kObjectTolerance} %)`);
    if (!flipY) pass = pass && Math.abs(rel) <= kObjectTolerance;
  }
  console.log(`render-normals: ${flipY ? 'flipped green control (must exceed the bound): ' : ''}${pass ? 'passed' : 'FAILED'}`);
  process.exit(pass ? 0 : 1);
}
const server = http.createServer((req, res) => {
  if (req.method === 'POST' && req.url === '/done') {
    let body = '';
    req.on('data', (c) => { body += c; });
    req.on('end', () => { res.end('ok'); finish(JSON.parse(body)); });
    return;
  }
  let file = files[req.url];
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
  const profile = fs.mkdtempSync(path.join(require('os').tmpdir(), 'render-normals-'));
  browser = spawn('chromium', ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
                               '--disable-gpu-sandbox', `--user-data-dir=${profile}`, url], { stdio: 'ignore' });
  browser.on('error', (e) => finish({ error: `chromium: ${e.message} (scripts/install-deps.sh installs it)` }));
  browser.on('exit', (code) => { if (code !== null && code !== 0) finish({ error: `chromium exited with ${code}` }); });
});
