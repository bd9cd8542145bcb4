// esbuild entry for static/vendor/three.js (scripts/setup_web.sh): three.js and the one add-on
// the view uses, as a single ES module. three's own build is split into files that import each
// other by relative URL; those requests would lack the ?token= a remote view requires.
export * from "three";
export { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
