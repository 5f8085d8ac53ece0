// Renders a bake's result.glb with three.js in headless Chromium (scripts/render-harness.js) and
// compares view-space normals (MeshNormalMaterial) from six views over the pixels the renders cover.
//
// RESULT.glb HIGH.glb [OBJECT.png]: beside its high-resolution source, the RMS normal error of the
// result with its own normal map (its material's normalTexture, the tangent frame of its NORMAL and
// TANGENT) against the same mesh without it. Fails unless the map lowers the error to at most 0.9 of
// the bare mesh's (docs/FORMAT.md §4, §7.1).
// With --flip-y the map is rendered with its green channel flipped (the other bitangent convention),
// a control: it passes only when the render works and the ratio then exceeds 0.9, so that the check
// is shown to be able to fail.
// With OBJECT.png (the texture.png of the same bake with --normal-space object, the same atlas) the
// result is also rendered with that map as three.js's ObjectSpaceNormalMap, and the tangent-space
// map's error must be within 5 % of it.
//
// --same A.glb B.glb: two results, each rendered with its own normal map, framed by A's bounds;
// passes when the renders agree: the same pixels covered, and no channel of the 8-bit read-back
// differing by more than kSameMaxSteps (0: the same bytes on screen). It reports the largest
// difference and the RMS normal difference (a remote bake against a local one:
// tests/e2e/render-remote.sh). With --expect-difference, a control: it passes only when the renders
// work and differ beyond that bound.
//
// Usage: node scripts/render-normals.js [--flip-y] RESULT.glb HIGH.glb [OBJECT.png]
//        node scripts/render-normals.js --same [--expect-difference] A.glb B.glb
// (three from .tools/node, the system chromium)
const { renderPage, served } = require('./render-harness');

const kObjectTolerance = 0.05;
const kMaxRatio = 0.9;
const kSameMaxSteps = 0;

const body = `
import * as THREE from 'three';
import { load, perMesh, Views, Differences } from '/views.js';
// Each mesh with the normal map its material holds (GLTFLoader: normalTexture, normalScale), the
// green channel flipped with flipY.
function ownNormalMaps(scene, name, flipY) {
  return perMesh(scene, (m, o) => {
    if (!m.normalMap) throw new Error(name + ' has no normalTexture');
    if (!o.geometry.attributes.tangent) throw new Error(name + ' has a mesh without TANGENT');
    const scale = m.normalScale.clone();
    if (flipY) scale.y = -scale.y;
    return new THREE.MeshNormalMaterial({ normalMap: m.normalMap, normalScale: scale });
  });
}
async function same() {
  const [a, b] = await load('/a.glb', '/b.glb');
  const views = new Views(a.scene);
  const ma = ownNormalMaps(a.scene, 'A', false), mb = ownNormalMaps(b.scene, 'B', false);
  const diff = new Differences(1, (q) => q);
  for (const _ of views.each()) diff.add(views.render(a.scene, ma), [views.render(b.scene, mb)]);
  return { pixels: diff.pixels, uncovered: diff.uncovered, max_steps: diff.max[0],
           rms_normal: diff.rms(0) / 255 * 2, renderer: views.rendererName() };
}
async function againstSource() {
  const [low, high] = await load('/low.glb', '/high.glb');
  const views = new Views(high.scene);
  const withMap = ownNormalMaps(low.scene, 'result.glb', config.flipY);
  // The object-space map of the same atlas (--normal-space object), set up by hand: no glTF slot.
  let objectMap = null;
  if (config.objectPng) {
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
  const diff = new Differences(3, (q) => q / 255 * 2 - 1);
  for (const _ of views.each()) {
    const h = views.render(high.scene, plain), a = views.render(low.scene, withMap), b = views.render(low.scene, bare);
    const o = objectMap ? views.render(low.scene, objectMap) : a;
    diff.add(h, [a, b, o]);
  }
  return { pixels: diff.pixels, rms_with_map: diff.rms(0), rms_without_map: diff.rms(1),
           rms_object_map: objectMap ? diff.rms(2) : null, renderer: views.rendererName() };
}
async function main() { return config.same ? same() : againstSource(); }
`;

function fail(error) {
  console.log(`render-normals: FAILED: ${error}`);
  process.exit(1);
}

// Reports a --same comparison; true when it passes.
function judgeSame(r, expectDifference) {
  const differs = r.uncovered > 0 || r.max_steps > kSameMaxSteps;
  console.log(`render-normals: ${r.pixels} pixels both cover (${r.renderer}), ${r.uncovered} covered by one only; ` +
              `largest channel difference ${r.max_steps} of 255 (bound ${kSameMaxSteps}), RMS normal difference ` +
              `${r.rms_normal.toFixed(6)}`);
  const pass = r.pixels > 1000 && (expectDifference ? differs : !differs);
  console.log(`render-normals: ${expectDifference ? 'control (must differ beyond the bound): ' : 'same render: '}` +
              `${pass ? 'passed' : 'FAILED'}`);
  return pass;
}

// Reports a comparison against the source; true when it passes.
function judgeAgainstSource(r, flipY) {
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
  return pass;
}

async function run() {
  const args = process.argv.slice(2);
  const flag = (name) => { const i = args.indexOf(name); if (i >= 0) args.splice(i, 1); return i >= 0; };
  const same = flag('--same'), expectDifference = flag('--expect-difference'), flipY = flag('--flip-y');
  let files, config;
  if (same) {
    if (args.length !== 2 || flipY) fail('usage: render-normals.js --same [--expect-difference] A.glb B.glb');
    files = { '/a.glb': served(args[0]), '/b.glb': served(args[1]) };
    config = { same };
  } else {
    if (args.length < 2 || args.length > 3 || expectDifference) {
      fail('usage: render-normals.js [--flip-y] RESULT.glb HIGH.glb [OBJECT.png]');
    }
    const [resultGlb, highGlb, objectPng] = args;
    files = { '/low.glb': served(resultGlb), '/high.glb': served(highGlb) };
    if (objectPng) files['/object.png'] = served(objectPng);
    config = { flipY, objectPng: !!objectPng };
  }
  const r = await renderPage({ name: 'render-normals', body, config, files });
  if (r.error) fail(r.error);
  process.exit((same ? judgeSame(r, expectDifference) : judgeAgainstSource(r, flipY)) ? 0 : 1);
}
run();
