// The 3D view's camera, shared by the panels: look at a robot, follow it, frame a set of objects
// (the keyframe editor's "view": the robot and its ghost). The meshcat viewer is window.touchlineViewer
// (Scene3D puts it there). Its scene is rotated −90° about x so that the field's z is three.js's y:
// field (x, y, z) is view (x, z, −y); the camera and the orbit controls work in view coordinates.
// window.touchlineCamera.target() gives the orbit target in field coordinates (for tests).

declare const MeshCat: any;

export type Vec3 = [number, number, number];

export function getViewer(): any {
  return (window as any).touchlineViewer ?? null;
}

export const fieldToView = (p: Vec3): Vec3 => [p[0], p[2], -p[1]];
export const viewToField = (p: Vec3): Vec3 => [p[0], -p[2], p[1]];

/** The eye that shows a sphere (centre, radius; view coordinates) whole, looking from `dir` (the
 * horizontal direction from the centre towards the eye, any length) at `elevationDeg` above it. */
export function frameEye(centre: Vec3, radius: number, vfovDeg: number, aspect: number, dir: [number, number],
                         elevationDeg: number): Vec3 {
  const half = (vfovDeg * Math.PI) / 360;
  const fit = Math.min(half, Math.atan(Math.tan(half) * Math.max(aspect, 0.1)));
  return eyeAt(centre, radius / Math.sin(fit), dir, elevationDeg);
}

/** The eye `dist` m from `centre`, horizontally towards `dir` (view x, z) and `elevationDeg` above. */
export function eyeAt(centre: Vec3, dist: number, dir: [number, number], elevationDeg: number): Vec3 {
  const n = Math.hypot(dir[0], dir[1]) || 1;
  const el = (elevationDeg * Math.PI) / 180;
  const h = Math.cos(el) * dist;
  return [centre[0] + (dir[0] / n) * h, centre[1] + Math.sin(el) * dist, centre[2] + (dir[1] / n) * h];
}

/** The horizontal direction (view x, z) from the orbit target to the camera: where we look from now. */
function currentDir(viewer: any): [number, number] {
  const c = viewer.camera.position, t = viewer.controls.target;
  const d: [number, number] = [c.x - t.x, c.z - t.z];
  return Math.hypot(d[0], d[1]) > 1e-6 ? d : [0, 1];
}

function currentElevationDeg(viewer: any): number {
  const c = viewer.camera.position, t = viewer.controls.target;
  const el = (Math.atan2(c.y - t.y, Math.hypot(c.x - t.x, c.z - t.z)) * 180) / Math.PI;
  return Math.min(Math.max(el, 12), 70);
}

/** The group of a robot's bodies in the meshcat scene, or null. */
export function robotObject(viewer: any, robot: string): any | null {
  try {
    return viewer.scene_tree.children["touchline"].children["robots"].children[robot]?.object ?? null;
  } catch {
    return null;
  }
}

/** A robot's torso in view coordinates, or null (no such robot, or its geometry has not arrived). */
export function torsoView(viewer: any, robot: string): Vec3 | null {
  const torso = robotObject(viewer, robot)?.children?.find((c: any) => c.name === "torso");
  if (!torso) return null;
  torso.updateWorldMatrix(true, false);
  const p = new MeshCat.THREE.Vector3();
  torso.getWorldPosition(p);
  return [p.x, p.y, p.z];
}

/** Which way a robot faces, horizontally in view coordinates, or null while it lies (no heading). */
function facingView(viewer: any, robot: string): [number, number] | null {
  const torso = robotObject(viewer, robot)?.children?.find((c: any) => c.name === "torso");
  if (!torso) return null;
  const T = MeshCat.THREE;
  const q = new T.Quaternion();
  torso.getWorldQuaternion(q);
  const fwd = new T.Vector3(1, 0, 0).applyQuaternion(q);
  return Math.hypot(fwd.x, fwd.z) > 0.5 ? [fwd.x, fwd.z] : null;
}

function place(viewer: any, target: Vec3, eye: Vec3) {
  viewer.controls.target.set(...target);
  const e = new MeshCat.THREE.Vector3(...eye);
  viewer.camera.parent?.worldToLocal(e); // the camera sits under /Cameras/default/rotated
  viewer.camera.position.copy(e);
  viewer.controls.update();
  viewer.set_dirty();
}

/** Look at a robot's torso from where the camera looks now, `distance` m away. False if no robot. */
export function focusRobot(viewer: any, robot: string, distance = 1.8): boolean {
  const t = torsoView(viewer, robot);
  if (!t) return false;
  place(viewer, t, eyeAt(t, distance, currentDir(viewer), currentElevationDeg(viewer)));
  return true;
}

/** Keep looking at a robot as it moves: shift target and camera by the torso's displacement (the
 * user can still orbit and zoom around it). Call on every frame. False if the robot is missing. */
export function followRobot(viewer: any, robot: string): boolean {
  const t = torsoView(viewer, robot);
  if (!t) return false;
  const tg = viewer.controls.target;
  const d = [t[0] - tg.x, t[1] - tg.y, t[2] - tg.z];
  if (Math.hypot(d[0], d[1], d[2]) < 1e-5) return true;
  const c = viewer.camera.position.clone();
  viewer.camera.parent?.localToWorld(c);
  place(viewer, t, [c.x + d[0], c.y + d[1], c.z + d[2]]);
  return true;
}

/** Frame every given object (a robot's group, the ghost, ...) whole, from the front of `robot` when
 * it stands (turned a little to its right), else from where the camera looks now. */
export function frameObjects(viewer: any, objects: any[], robot?: string): boolean {
  const T = MeshCat.THREE;
  const box = new T.Box3();
  viewer.scene.updateMatrixWorld(true);
  for (const o of objects) if (o) box.expandByObject(o);
  if (box.isEmpty()) return false;
  const sphere = new T.Sphere();
  box.getBoundingSphere(sphere);
  const c: Vec3 = [sphere.center.x, sphere.center.y, sphere.center.z];
  let dir = currentDir(viewer);
  const f = robot ? facingView(viewer, robot) : null;
  if (f) {
    const a = (-20 * Math.PI) / 180; // a quarter-profile from the robot's front-right
    dir = [f[0] * Math.cos(a) - f[1] * Math.sin(a), f[0] * Math.sin(a) + f[1] * Math.cos(a)];
  }
  const eye = frameEye(c, Math.max(sphere.radius, 0.35) * 1.1, viewer.camera.fov, viewer.camera.aspect, dir, 22);
  place(viewer, c, eye);
  return true;
}

/** Frame a robot and another object beside it (the keyframe editor's ghost). */
export function frameRobotAnd(robot: string, other: any): boolean {
  const viewer = getViewer();
  if (!viewer) return false;
  return frameObjects(viewer, [robotObject(viewer, robot), other], robot);
}

/** window.touchlineCamera: the orbit target and the eye in field coordinates (Scene3D installs it). */
export const cameraTestHook = {
  target: (): Vec3 | null => {
    const v = getViewer();
    return v ? viewToField([v.controls.target.x, v.controls.target.y, v.controls.target.z]) : null;
  },
  eye: (): Vec3 | null => {
    const v = getViewer();
    if (!v) return null;
    const p = v.camera.position.clone();
    v.camera.parent?.localToWorld(p);
    return viewToField([p.x, p.y, p.z]);
  },
};
