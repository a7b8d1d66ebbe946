// The API client: JSON over fetch, the bearer token from localStorage, errors as ApiError with
// the server's `{code, message}`. A 401 on a write also explains how to get a token.

const BASE = "/api/v1";
const TOKEN_KEY = "dexfly.token";

export class ApiError extends Error {
  constructor(status, code, message) {
    super(message);
    this.status = status;
    this.code = code;
  }
}

export function getToken() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(t) {
  if (t) localStorage.setItem(TOKEN_KEY, t);
  else localStorage.removeItem(TOKEN_KEY);
  window.dispatchEvent(new CustomEvent("token-changed"));
}

async function errorOf(resp) {
  let code = "http_" + resp.status;
  let message = resp.statusText || "request failed";
  try {
    const body = await resp.json();
    if (body && body.code) ({ code, message } = body);
  } catch { /* not JSON: keep the status line */ }
  if (resp.status === 401) {
    message = getToken()
      ? `Write refused (401): the saved token is not valid any more. ${message}`
      : "Write refused (401): this action needs an API token. Paste one in the token box at the top right " +
        "(make one with `dexfly-server token create --name you`).";
  }
  return new ApiError(resp.status, code, message);
}

export async function request(method, path, { body, headers = {}, raw = false, signal } = {}) {
  const h = { ...headers };
  const token = getToken();
  // Reads send it too: a server started with --auth-reads needs it.
  if (token) h.Authorization = `Bearer ${token}`;
  let payload = body;
  if (body !== undefined && !(body instanceof Blob) && !(body instanceof ArrayBuffer) && !(body instanceof FormData)) {
    payload = JSON.stringify(body);
    h["Content-Type"] = "application/json";
  }
  const resp = await fetch(BASE + path, { method, headers: h, body: payload, signal });
  if (!resp.ok) {
    const e = await errorOf(resp);
    if (e.status === 401) window.dispatchEvent(new CustomEvent("unauthorized", { detail: e }));
    throw e;
  }
  if (raw) return resp;
  if (resp.status === 204) return null;
  return resp.json();
}

export const get = (path) => request("GET", path);
export const post = (path, body, opts = {}) => request("POST", path, { body, ...opts });

export const url = (path) => BASE + path;

/**
 * An image of the API (a camera frame, a thumbnail) as an object URL for an `<img>`: fetched like
 * every request, with the token, since an `<img src>` cannot send it. The caller revokes the URL.
 */
export async function imageUrl(path, { signal } = {}) {
  const resp = await request("GET", path, { raw: true, signal });
  return URL.createObjectURL(await resp.blob());
}

/** Runs `tasks` (functions returning promises) `width` at a time: a page of images stays under a
 * token's in-flight cap (the server's --max-inflight-per-token) when reads need the token. */
export async function pool(tasks, width = 4) {
  const queue = [...tasks];
  const run = async () => { while (queue.length) await queue.shift()(); };
  await Promise.all(Array.from({ length: Math.min(width, queue.length) }, run));
}
