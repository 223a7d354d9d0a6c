// REST calls to the server (OpenAPI at /docs). Errors carry the server's reason.
export async function api<T = any>(method: "GET" | "POST", path: string, body?: unknown): Promise<T> {
  const res = await fetch(path, {
    method,
    headers: body === undefined ? undefined : { "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const data = await res.json().catch(() => ({}));
  if (!res.ok) {
    // the reason; a structured detail (e.g. a walk pattern's collision warning) rides along
    const msg = typeof data.detail === "string" ? data.detail : data.detail?.message ?? `${res.status} ${res.statusText}`;
    throw Object.assign(new Error(msg), { status: res.status, detail: data.detail });
  }
  return data as T;
}
