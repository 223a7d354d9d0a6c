// REST calls of the keyframe editor (GET/POST/PUT/DELETE). A failed call throws an ApiError with
// the server's reason and, for invalid motions, its problems (each with frame and joint).
export type Problem = { message: string; frame: number | null; joint: string | null; key: string | null };

export class ApiError extends Error {
  constructor(message: string, public status: number, public problems: Problem[] = [], public conflict = false) {
    super(message);
  }
}

// The version (a hash of the file) of each motion as this tab last opened or saved it: a save
// sends it, and the server refuses (409, `conflict`) if the file changed since (another tab, or on disk).
const VERSIONS_KEY = "touchline.keyframes.versions"; // per tab (sessionStorage): each tab has its own
function versions(): Record<string, string> {
  try {
    return JSON.parse(sessionStorage.getItem(VERSIONS_KEY) ?? "{}") ?? {};
  } catch {
    return {};
  }
}
export function knownVersion(name: string): string | undefined {
  return versions()[name];
}
export function rememberVersion(name: string, version: string | undefined | null) {
  const v = versions();
  if (version) v[name] = version;
  else delete v[name];
  try {
    sessionStorage.setItem(VERSIONS_KEY, JSON.stringify(v));
  } catch {
    /* storage full: saves then go unchecked */
  }
}

export async function kfApi<T = any>(method: "GET" | "POST" | "PUT" | "DELETE", path: string, body?: unknown): Promise<T> {
  const res = await fetch(path, {
    method,
    headers: body === undefined ? undefined : { "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const data = await res.json().catch(() => ({}));
  if (!res.ok) {
    const d = data.detail;
    if (d && typeof d === "object")
      throw new ApiError(d.message ?? `${res.status}`, res.status, d.problems ?? [], d.conflict === true);
    throw new ApiError(typeof d === "string" ? d : `${res.status} ${res.statusText}`, res.status);
  }
  return data as T;
}
