// The ghost robot in the 3D view: a translucent copy of a robot's meshcat bodies under its own
// scene path (/touchline_ghost), moved to the body poses the server computes by forward
// kinematics (POST /api/keyframes/ghost, no physics). Requests are latest-wins: while one is in
// flight only the newest pose waits, so scrubbing never queues up.
import { frameRobotAnd } from "../scene3d/camera";
import { kfApi } from "./api";
import type { Pose } from "./model";

declare const MeshCat: any;

export type GhostBase = "feet" | "front" | "back";

export class Ghost {
  private root: any = null; // the cloned robot group
  private busy = false;
  private pending: { pose: Pose; base: GhostBase; robot: string } | null = null;
  visible = true;
  private built = false;
  private focused = false;
  private robot = ""; // the robot the ghost stands beside
  updates = 0;
  onUpdate: (n: number) => void = () => {};

  private viewer(): any {
    return (window as any).touchlineViewer ?? null;
  }

  /** Build the ghost from the 3D view's robot (once its geometry arrived); false if not possible yet. */
  private ensure(robot: string): boolean {
    const viewer = this.viewer();
    if (!viewer) return false;
    if (this.root && this.attached(viewer)) return true;
    let src: any;
    try {
      src = viewer.scene_tree.children["touchline"]?.children["robots"]?.children[robot]?.object;
    } catch {
      return false;
    }
    if (!src || src.children.length === 0) return false;
    const T = MeshCat.THREE;
    const material = new T.MeshLambertMaterial({ color: 0x8fe8ff, transparent: true, opacity: 0.42, depthWrite: false });
    const g = src.clone(true);
    g.traverse((o: any) => {
      if (o.isMesh) {
        o.material = material;
        o.renderOrder = 2;
      }
    });
    g.name = "ghost";
    const holder = viewer.scene_tree.find(["touchline_ghost"]).object;
    for (const c of [...holder.children]) holder.remove(c);
    holder.add(g);
    this.root = g;
    this.built = true;
    return true;
  }

  private attached(viewer: any): boolean {
    for (let o = this.root; o; o = o.parent) if (o === viewer.scene) return true;
    return false;
  }

  setVisible(v: boolean) {
    this.visible = v;
    const viewer = this.viewer();
    if (this.root) this.root.visible = v;
    viewer?.set_dirty();
  }

  show(pose: Pose, base: GhostBase, robot: string) {
    this.pending = { pose, base, robot };
    if (!this.busy) void this.flush();
  }

  private async flush() {
    while (this.pending) {
      const job = this.pending;
      this.pending = null;
      this.busy = true;
      try {
        const r = await kfApi("POST", "/api/keyframes/ghost", { angles_deg: job.pose, base: job.base, robot: job.robot });
        this.robot = job.robot;
        if (this.ensure(job.robot)) this.apply(r.bodies);
        else this.pending ??= job; // the 3D view has no robot yet: try again with the next update
      } catch (e) {
        console.warn("ghost:", e);
      } finally {
        this.busy = false;
      }
      if (this.pending === job) {
        await new Promise((res) => setTimeout(res, 500));
      }
    }
  }

  private apply(bodies: Record<string, number[]>) {
    const T = MeshCat.THREE;
    const m = new T.Matrix4();
    for (const child of this.root.children) {
      const b = bodies[child.name];
      if (!b) continue;
      m.fromArray(b);
      m.decompose(child.position, child.quaternion, child.scale);
    }
    this.root.visible = this.visible;
    if (this.built && !this.focused) this.focus(); // the first time: look at the ghost and its robot
    this.updates++;
    this.viewer()?.set_dirty();
    this.onUpdate(this.updates);
  }

  /** Frame the ghost and the robot beside it in the 3D view, wherever they are, from the robot's front. */
  focus() {
    if (this.root && frameRobotAnd(this.robot, this.root)) this.focused = true;
  }

  /** The ghost torso's world position (for tests and the readout). */
  torso(): number[] | null {
    const t = this.root?.children.find((c: any) => c.name === "torso");
    return t ? [t.position.x, t.position.y, t.position.z] : null;
  }

  dispose() {
    const viewer = this.viewer();
    if (this.root?.parent) this.root.parent.remove(this.root);
    this.root = null;
    viewer?.set_dirty();
  }
}
