// The 3D view: the vehicle as a flat plate with four arms (paper's Fig. 3), motor thrust bars,
// body axes, a ground grid and the position trail.
//
// Frames. The host works in North-East-Down (N) and body x forward, y right, z down (B);
// three.js is y-up. The mapping used for both, a proper rotation (determinant +1):
//     three.x = East,  three.y = Up = -Down,  three.z = -North
// i.e. toThree(a, b, c) = (b, -c, -a) for N (north, east, down) and B (forward, right, down)
// components alike, so the default camera direction (-z) looks north with east to the right.
// Yaw-pitch-roll (3-2-1) about N's down, east, north axes become rotations about three's
// -y, +x, -z: R = Ry(-yaw) Rx(pitch) Rz(-roll), three's Euler order "YXZ".
import * as THREE from "three";
import { OrbitControls } from "three";

export const toThree = (a, b, c, out = new THREE.Vector3()) => out.set(b, -c, -a);

const ARM_M = 0.225;                       // arm length (0.45 m frame), docs/design.md
const BAR_M = 0.35;                        // thrust bar height at the maximum pulse
const TRAIL_POINTS = 4000;
// Paper numbering (docs/design.md, Mixer): motor 1 rear, 2 right, 3 left, 4 front; body x, y.
const MOTORS = [[-ARM_M, 0], [0, ARM_M], [0, -ARM_M], [ARM_M, 0]];
const MOTOR_COLORS = [0x3d6fd1, 0xe08a1e, 0xe08a1e, 0x3d6fd1];  // CW pair blue, CCW pair orange

function mesh(geometry, color, opts = {}) {
  return new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ color, ...opts }));
}

// The ground: a grid in the N-E plane through the origin (z = 0). Built of one segment per cell
// edge, not GridHelper's long lines: software WebGL (SwiftShader, headless Chromium) drops a
// whole line once it reaches behind the camera.
function groundGrid(half, step) {
  const v = [];
  for (let a = -half; a <= half; a += step) {
    for (let b = -half; b < half; b += step) {
      v.push(a, 0, b, a, 0, b + step, b, 0, a, b + step, 0, a);   // one N and one E segment
    }
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(v, 3));
  return new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xa3abb5 }));
}

export class VehicleScene {
  constructor(canvas, motorUs) {
    this.motorUs = motorUs;                // [min, max] ESC pulse, us
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xeef1f5);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, 5, 3);
    this.scene.add(sun);

    this.scene.add(groundGrid(20, 0.5));
    // North and East on the ground at the origin, dark so as not to be taken for body axes.
    const o = new THREE.Vector3(0, 0.002, 0);
    this.scene.add(new THREE.ArrowHelper(toThree(1, 0, 0), o, 1.0, 0x1d2430, 0.1, 0.05));
    this.scene.add(new THREE.ArrowHelper(toThree(0, 1, 0), o, 0.6, 0x6b7380, 0.1, 0.05));

    this.body = this._vehicle();
    this.scene.add(this.body);

    this.trail = new Float32Array(3 * TRAIL_POINTS);
    this.trailCount = 0;
    this.trailGeom = new THREE.BufferGeometry();
    this.trailGeom.setAttribute("position", new THREE.BufferAttribute(this.trail, 3));
    this.trailGeom.setDrawRange(0, 0);
    const trail = new THREE.Line(this.trailGeom, new THREE.LineBasicMaterial({ color: 0x7b3fb5 }));
    trail.frustumCulled = false;           // its bounding sphere would be the first point's
    this.scene.add(trail);

    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
    this.camera.position.set(1.1, 0.8, 0.9);   // east-south of the vehicle, above
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0, 0);
    this.controls.update();
    new ResizeObserver(() => this._resize(canvas)).observe(canvas.parentElement);
    this._resize(canvas);
  }

  // Built in body components mapped by toThree, so the group's rotation is the attitude.
  _vehicle() {
    const g = new THREE.Group();
    const plate = mesh(new THREE.CylinderGeometry(0.09, 0.09, 0.012, 40), 0x2e3a4b);
    g.add(plate);                                // cylinder axis = three y = body -z: flat plate
    g.add(mesh(new THREE.BoxGeometry(0.022, 0.012, 2 * ARM_M), 0x55606e));   // along body x
    g.add(mesh(new THREE.BoxGeometry(2 * ARM_M, 0.012, 0.022), 0x55606e));   // along body y
    this.bars = MOTORS.map(([x, y], i) => {
      const pod = mesh(new THREE.CylinderGeometry(0.022, 0.022, 0.04, 20), MOTOR_COLORS[i]);
      pod.position.copy(toThree(x, y, 0));
      g.add(pod);
      const rotor = mesh(new THREE.CylinderGeometry(0.1, 0.1, 0.002, 40), MOTOR_COLORS[i],
                         { transparent: true, opacity: 0.25 });
      rotor.position.copy(toThree(x, y, -0.025));
      g.add(rotor);
      const bar = mesh(new THREE.BoxGeometry(0.018, 1, 0.018), MOTOR_COLORS[i]);
      bar.position.copy(toThree(x, y, 0));
      g.add(bar);
      return bar;
    });
    const axes = [[toThree(1, 0, 0), 0xc0392b], [toThree(0, 1, 0), 0x1f8b4c],
                  [toThree(0, 0, 1), 0x2e6fd1]];
    for (const [dir, color] of axes) {
      g.add(new THREE.ArrowHelper(dir, new THREE.Vector3(), 0.4, color, 0.06, 0.03));
    }
    return g;
  }

  _resize(canvas) {
    const { clientWidth: w, clientHeight: h } = canvas.parentElement;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / Math.max(h, 1);
    this.camera.updateProjectionMatrix();
  }

  // state: SI, N frame position (m) and 3-2-1 angles (rad); motors: pulse widths (us).
  update(s, motors) {
    const p = toThree(s.x, s.y, s.z);
    // The camera keeps its offset from the vehicle, so orbiting and zoom survive the motion.
    this.camera.position.add(p.clone().sub(this.controls.target));
    this.controls.target.copy(p);
    this.body.position.copy(p);
    this.body.rotation.set(s.pitch, -s.yaw, -s.roll, "YXZ");
    const [lo, hi] = this.motorUs;
    this.bars.forEach((bar, i) => {
      const h = BAR_M * Math.min(Math.max((motors[i] - lo) / (hi - lo), 0), 1) + 1e-3;
      bar.scale.y = h;
      bar.position.y = h / 2;              // grows up (body -z) from the motor
    });
    this._trail(p);
  }

  _trail(p) {
    const n = this.trailCount;
    const last = n ? new THREE.Vector3().fromArray(this.trail, 3 * (n - 1)) : null;
    if (last && last.distanceTo(p) < 0.005) return;
    if (n === TRAIL_POINTS) this.trail.copyWithin(0, 3);   // drop the oldest point
    p.toArray(this.trail, 3 * Math.min(n, TRAIL_POINTS - 1));
    this.trailCount = Math.min(n + 1, TRAIL_POINTS);
    this.trailGeom.setDrawRange(0, this.trailCount);
    this.trailGeom.attributes.position.needsUpdate = true;
  }

  // Renders, then reads the attitude back from the object's world matrix: what is on screen,
  // in rad (roll, pitch, yaw), for tests and the page's readout.
  render() {
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    const q = new THREE.Quaternion();
    this.body.matrixWorld.decompose(new THREE.Vector3(), q, new THREE.Vector3());
    const e = new THREE.Euler().setFromQuaternion(q, "YXZ");
    return { roll: -e.z, pitch: e.x, yaw: -e.y };
  }
}
