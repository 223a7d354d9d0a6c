// Pure helpers of the Shared memory panel: units (radians or degrees) and the field filter.

export type FieldSchema = { name: string; type: string; shape: number[]; unit: string; desc: string; labels?: string[] };

const RAD_TO_DEG = 180 / Math.PI;
const ANGULAR: Record<string, string> = { rad: "deg", "rad/s": "deg/s" };

/** One unit per index of the first dimension: "m, m, rad" names the three elements of a pose;
 * any other unit applies to every element. */
export function elementUnits(unit: string, count: number): string[] {
  const parts = unit.split(",").map((u) => u.trim());
  return parts.length > 1 && parts.length === count ? parts : Array(count).fill(unit);
}

/** The unit shown: radians become degrees when `degrees` is on (also inside "m, m, rad"). */
export function shownUnit(unit: string, degrees: boolean): string {
  if (!degrees) return unit;
  return unit
    .split(",")
    .map((u) => {
      const t = u.trim();
      return u.replace(t, ANGULAR[t] ?? t);
    })
    .join(",");
}

/** A value (number, or nested arrays of numbers) in the unit shown; non-angles pass unchanged. */
export function shownValue(value: any, unit: string, degrees: boolean): any {
  if (!degrees || !(unit in ANGULAR)) return value;
  if (typeof value === "number") return value * RAD_TO_DEG;
  if (Array.isArray(value)) return value.map((v) => shownValue(v, unit, degrees));
  return value;
}

/** The field's value converted element-wise (first dimension) with its per-element units. */
export function shownField(value: any, field: FieldSchema, degrees: boolean): any {
  if (!Array.isArray(value) || !field.shape.length) return shownValue(value, field.unit, degrees);
  const units = elementUnits(field.unit, value.length);
  return value.map((v, i) => shownValue(v, units[i], degrees));
}

/** Which of a field to show for `filter` (case-insensitive): "all" when the table, the field's name or
 * its description matches, the indices of the matching element labels ("LKnee" finds LKneePitch in
 * dcm.sensor.position), or null when nothing matches. */
export function matchField(field: FieldSchema, table: string, filter: string): "all" | number[] | null {
  const f = filter.trim().toLowerCase();
  if (!f) return "all";
  if (table.toLowerCase().includes(f) || field.name.toLowerCase().includes(f) || field.desc.toLowerCase().includes(f)) {
    return "all";
  }
  const hits = (field.labels ?? []).flatMap((l, i) => (l.toLowerCase().includes(f) ? [i] : []));
  return hits.length ? hits : null;
}

export function fmt(v: any): string {
  if (v === null || v === undefined) return "—";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(Math.abs(v) >= 100 ? 1 : 4);
  if (Array.isArray(v)) return v.map(fmt).join(" ");
  return String(v);
}
