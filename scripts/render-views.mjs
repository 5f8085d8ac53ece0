// The page side of the render scripts (served by render-harness.js as /views.js): glTF loading, six
// orthographic views along ±x, ±y, ±z of N × N pixels framing a bounding sphere, the 8-bit RGBA
// read-back of a render, and the per-pixel differences of renders over the pixels they all cover.
import * as THREE from 'three';
import { GLTFLoader } from '/three/examples/jsm/loaders/GLTFLoader.js';

export const N = 256;

export function load(...urls) {
  const loader = new GLTFLoader();
  return Promise.all(urls.map((u) => loader.loadAsync(u)));
}

// Each mesh of scene with the material make(its loaded material, the mesh) returns, as render() takes it.
export function perMesh(scene, make) {
  const materials = new Map();
  scene.traverse((o) => { if (o.isMesh) materials.set(o, make(o.material, o)); });
  return materials;
}

export class Views {
  // Frames the bounding sphere of `framed` (an Object3D), enlarged by 5 %.
  constructor(framed) {
    this.renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    this.renderer.setSize(N, N);
    this.renderer.setClearColor(0x000000, 0);
    document.body.appendChild(this.renderer.domElement);
    const box = new THREE.Box3().setFromObject(framed);
    this.sphere = box.getBoundingSphere(new THREE.Sphere());
    const r = this.sphere.radius * 1.05;
    this.radius = r;
    this.camera = new THREE.OrthographicCamera(-r, r, r, -r, 0.01, 10 * r);
  }

  // Places the camera for each of the six views in turn.
  *each() {
    for (const d of [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]) {
      this.camera.position.copy(this.sphere.center).add(new THREE.Vector3(...d).multiplyScalar(3 * this.radius));
      this.camera.up.set(d[1] !== 0 ? 1 : 0, d[1] !== 0 ? 0 : 1, 0);
      this.camera.lookAt(this.sphere.center);
      this.camera.updateMatrixWorld();
      yield d;
    }
  }

  // The RGBA bytes of scene rendered from the current view with material on every mesh (a Material,
  // or a Map from perMesh()).
  render(scene, material) {
    scene.traverse((o) => { if (o.isMesh) o.material = material instanceof Map ? material.get(o) : material; });
    this.renderer.render(scene, this.camera);
    const px = new Uint8Array(N * N * 4);
    const gl = this.renderer.getContext();
    gl.readPixels(0, 0, N, N, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return px;
  }

  rendererName() {
    const gl = this.renderer.getContext();
    return gl.getParameter(gl.VERSION);
  }
}

// Differences of renders from a reference render, summed over views by add(): over the pixels that
// the reference and every other render cover (alpha 255), per other render the RMS over pixels of
// the length of its decoded RGB difference from the reference and the largest difference of one
// channel (decoded units); and the pixels that some but not all of them cover.
export class Differences {
  constructor(count, decode = (q) => q / 255) {
    this.decode = decode;
    this.sums = new Array(count).fill(0);
    this.max = new Array(count).fill(0);
    this.pixels = 0;
    this.uncovered = 0;
  }

  add(ref, others) {
    const d = this.decode;
    for (let i = 0; i < N * N * 4; i += 4) {
      const covered = others.filter((o) => o[i + 3] === 255).length + (ref[i + 3] === 255 ? 1 : 0);
      if (covered < others.length + 1) {
        if (covered > 0) ++this.uncovered;
        continue;
      }
      ++this.pixels;
      others.forEach((o, j) => {
        for (let k = 0; k < 3; ++k) {
          const e = d(o[i + k]) - d(ref[i + k]);
          this.sums[j] += e * e;
          this.max[j] = Math.max(this.max[j], Math.abs(e));
        }
      });
    }
  }

  rms(j) { return Math.sqrt(this.sums[j] / this.pixels); }
}
