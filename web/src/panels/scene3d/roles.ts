// Role tags in the 3D view: a small sprite (always facing the camera) above each robot with its role
// letter (G, A, D, S, D2) in the role's colour, from the "game" channel (server/game_view.py). Cheap:
// a tag's texture is drawn only when its role changes; following the robot is setting one position
// per robot per 3D frame, from the torso pose meshcat already holds.
import { roleColor } from "../game/game";

export type RoleOf = { id: string; role_letter: string; penalty: number; crashed: boolean };

export const TAG_HEIGHT_M = 0.42; // above the torso origin: just over the head of a standing NAO
const TAG_W_M = 0.22; // the tag's size near the camera (m) ...
const TAG_PER_M = 0.03; // ... and its growth with distance, so it stays readable from across the field

/** The texture's look for a role: its text and colours (crashed robots grey, penalised dimmed). */
export function tagLook(r: RoleOf): { text: string; fill: string; alpha: number } {
  return { text: r.role_letter, fill: r.crashed ? "#8a919c" : roleColor(r.role_letter), alpha: r.penalty ? 0.55 : 1 };
}

const lookKey = (r: RoleOf) => JSON.stringify(tagLook(r));

export class RoleTags {
  private tags = new Map<string, { sprite: any; texture: any; key: string }>();
  visible = true;

  constructor(private viewer: any, private THREE: any) {}

  /** New roles: (re)draw the tags whose look changed, drop the tags of robots that are gone. */
  update(robots: RoleOf[]): number {
    let drawn = 0;
    const seen = new Set<string>();
    for (const r of robots) {
      seen.add(r.id);
      const key = lookKey(r);
      let tag = this.tags.get(r.id);
      if (tag && tag.key === key) continue;
      if (!tag) {
        const canvas = document.createElement("canvas");
        canvas.width = 120;
        canvas.height = 72;
        const texture = new this.THREE.CanvasTexture(canvas);
        const sprite = new this.THREE.Sprite(new this.THREE.SpriteMaterial({ map: texture, depthTest: false, transparent: true }));
        sprite.renderOrder = 10; // over the robots, never hidden inside a head
        this.viewer.set_object(["touchline_ui", "roles", r.id], sprite);
        tag = { sprite, texture, key: "" };
        this.tags.set(r.id, tag);
      }
      paint(tag.texture.image as HTMLCanvasElement, tagLook(r));
      tag.texture.needsUpdate = true;
      tag.key = key;
      drawn++;
    }
    for (const [id, tag] of this.tags) {
      if (!seen.has(id)) {
        tag.sprite.visible = false;
        this.tags.delete(id);
      }
    }
    this.place();
    return drawn;
  }

  /** Put every tag above its robot's torso (after each 3D frame). */
  place(): void {
    const cam = this.viewer.camera?.position;
    const at = new this.THREE.Vector3();
    for (const [id, tag] of this.tags) {
      try {
        const p = this.viewer.scene_tree.find(["touchline", "robots", id, "torso"]).object.position;
        tag.sprite.position.set(p.x, p.y, p.z + TAG_HEIGHT_M);
        tag.sprite.updateMatrixWorld();
        const d = cam ? tag.sprite.getWorldPosition(at).distanceTo(cam) : 0;
        const w = Math.max(TAG_W_M, TAG_PER_M * d);
        tag.sprite.scale.set(w, 0.6 * w, 1);
        tag.sprite.visible = this.visible;
      } catch {
        tag.sprite.visible = false;
      }
    }
    this.viewer.set_dirty();
  }

  /** For tests: robot id -> the letter on its tag and where the tag is. */
  snapshot(): Record<string, { text: string; x: number; y: number; z: number; visible: boolean }> {
    const out: Record<string, any> = {};
    for (const [id, tag] of this.tags) {
      const p = tag.sprite.position;
      out[id] = { text: JSON.parse(tag.key).text, x: p.x, y: p.y, z: p.z, visible: tag.sprite.visible };
    }
    return out;
  }
}

function paint(canvas: HTMLCanvasElement, look: { text: string; fill: string; alpha: number }): void {
  const ctx = canvas.getContext("2d");
  if (!ctx) return;
  const { width: w, height: h } = canvas;
  ctx.clearRect(0, 0, w, h);
  ctx.globalAlpha = look.alpha;
  ctx.fillStyle = look.fill;
  ctx.strokeStyle = "#0b0d10";
  ctx.lineWidth = 5;
  ctx.beginPath();
  ctx.roundRect(4, 4, w - 8, h - 8, 14);
  ctx.fill();
  ctx.stroke();
  ctx.fillStyle = "#111111";
  ctx.font = `bold ${look.text.length > 1 ? 44 : 52}px system-ui, sans-serif`;
  ctx.textAlign = "center";
  ctx.textBaseline = "middle";
  ctx.fillText(look.text, w / 2, h / 2 + 3);
}
