// Renders a colour bake's result.glb with three.js in headless Chromium (scripts/render-harness.js)
// beside its coloured source, unlit (MeshBasicMaterial), from six orthographic views, and compares
// the colours on screen (8-bit sRGB read-back, three.js's default output) over the pixels all
// renders cover: the source with its COLOR_0 (vertexColors, linear) or, a textured source, its own
// baseColorTexture, the result with its own materials' maps (their baseColorTexture, which GLTFLoader
// reads as sRGB, docs/FORMAT.md §4, §7.1; with one atlas per material each part's own) and the bare
// result mesh in the source's mean colour (the vertex mean of COLOR_0, or the mean of the textured
// source's rendered pixels). The error is the RMS
// over pixels of the length of the RGB difference in sRGB units (0-1 per channel). Passes when the
// textured error is at most kMaxRms and at most kMaxRatio of the mean colour's.
// With --linear the same texture is read as linear data (colorSpace NoColorSpace: the sRGB-encoded
// values shown as they are stored, too light; the converse of the too-dark render of linear values
// read as sRGB), a control: it passes only when the render works and the check above then fails, so
// that the check is shown to be able to fail.
// With --no-mipmaps every map is sampled bilinearly at each pixel without its mip chain: where the
// parts cover few pixels (a scene framed whole), the mip levels of textures laid out differently
// differ more than their texels do (tests/assets scene.gltf's 64² checker: RMS 0.026 with mipmaps
// whatever the atlas, 0.003–0.008 without).
// Usage: node scripts/render-colors.js [--linear] [--no-mipmaps] RESULT.glb SOURCE.glb   (three from .tools/node,
// the system chromium)
const { renderPage, served } = require('./render-harness');

const kMaxRms = 0.02;
const kMaxRatio = 0.5;

const body = `
import * as THREE from 'three';
import { load, perMesh, Views, Differences } from '/views.js';
// With config.no_mipmaps a map is sampled bilinearly at each pixel, without its mip chain.
function unmipped(map) {
  if (!config.no_mipmaps) return map;
  map.minFilter = THREE.LinearFilter;
  map.generateMipmaps = false;
  map.needsUpdate = true;
  return map;
}
async function main() {
  const [result, source] = await load('/result.glb', '/source.glb');
  const views = new Views(source.scene);
  const mean = new THREE.Vector3();
  let vertices = 0;
  // The source's colour: its COLOR_0, or (a textured source) its own base colour texture and factor.
  let textured_source = false;
  const vertexColours = perMesh(source.scene, (m, o) => {
    const c = o.geometry.attributes.color;
    if (!c && m.map) {
      textured_source = true;
      return new THREE.MeshBasicMaterial({ map: unmipped(m.map), color: m.color });
    }
    if (!c) throw new Error('the source has a mesh with neither COLOR_0 nor baseColorTexture');
    for (let i = 0; i < c.count; ++i) mean.add(new THREE.Vector3(c.getX(i), c.getY(i), c.getZ(i)));
    vertices += c.count;
    return new THREE.MeshBasicMaterial({ vertexColors: true });
  });
  if (textured_source) {
    // The mean colour of the source's renders (sRGB read-back decoded to linear), for the control.
    let n = 0;
    for (const _ of views.each()) {
      const px = views.render(source.scene, vertexColours);
      for (let i = 0; i < px.length; i += 4) {
        if (px[i + 3] === 0) continue;
        const c = new THREE.Color().setRGB(px[i] / 255, px[i + 1] / 255, px[i + 2] / 255, THREE.SRGBColorSpace);
        mean.add(new THREE.Vector3(c.r, c.g, c.b));
        ++n;
      }
    }
    vertices = n;
  }
  mean.divideScalar(vertices);
  // The result's own map; with config.linear the same image read as linear data.
  const textured = perMesh(result.scene, (m) => {
    if (!m.map) throw new Error('result.glb has a mesh without baseColorTexture');
    if (m.map.colorSpace !== THREE.SRGBColorSpace) throw new Error('GLTFLoader did not read baseColorTexture as sRGB');
    let map = unmipped(m.map);
    if (config.linear) {
      map = m.map.clone();
      map.colorSpace = THREE.NoColorSpace;
      map.needsUpdate = true;
    }
    return new THREE.MeshBasicMaterial({ map, color: m.color });
  });
  const flat = new THREE.MeshBasicMaterial({ color: new THREE.Color(mean.x, mean.y, mean.z) });
  const diff = new Differences(2);
  for (const _ of views.each()) {
    diff.add(views.render(source.scene, vertexColours),
             [views.render(result.scene, textured), views.render(result.scene, flat)]);
  }
  return { pixels: diff.pixels, rms_textured: diff.rms(0), rms_mean_colour: diff.rms(1), mean: mean.toArray(),
           renderer: views.rendererName() };
}
`;

async function run() {
  const args = process.argv.slice(2);
  const linear = args.includes('--linear');
  const no_mipmaps = args.includes('--no-mipmaps');
  const paths = args.filter((a) => a !== '--linear' && a !== '--no-mipmaps');
  if (paths.length !== 2) {
    console.log('usage: render-colors.js [--linear] [--no-mipmaps] RESULT.glb SOURCE.glb');
    process.exit(1);
  }
  const r = await renderPage({ name: 'render-colors', body, config: { linear, no_mipmaps },
                               files: { '/result.glb': served(paths[0]), '/source.glb': served(paths[1]) } });
  if (r.error) {
    console.log(`render-colors: FAILED: ${r.error}`);
    process.exit(1);
  }
  const ratio = r.rms_textured / r.rms_mean_colour;
  console.log(`render-colors: ${r.pixels} pixels (${r.renderer}): RMS sRGB colour error with the ` +
              `${linear ? 'map read as linear' : 'map'} ${r.rms_textured.toFixed(5)} (bound ${kMaxRms}), ` +
              `of the mean colour (linear ${r.mean.map((x) => x.toFixed(3)).join(', ')}) ` +
              `${r.rms_mean_colour.toFixed(5)}, ratio ${ratio.toFixed(3)} (bound ${kMaxRatio})`);
  const within = r.rms_textured <= kMaxRms && ratio <= kMaxRatio;
  const pass = r.pixels > 1000 && (linear ? !within : within);
  console.log(`render-colors: ${linear ? 'linear-read control (must fail the bounds): ' : ''}${pass ? 'passed' : 'FAILED'}`);
  process.exit(pass ? 0 : 1);
}
run();
