// Calls to this server's API (the page's only backend), with the optional API key.
//
// URLs are relative to the page (/ui), so "v1/compare" is /v1/compare, also behind a path prefix.
// A 4xx/5xx answer is thrown as an ApiError carrying the RFC 9457 problem details the API sends:
// `errors` lists each offending field ("control_period", "resolvers[1].qp.margin") and its problem.

const KEY_STORAGE = "stribeck.apiKey";

export function apiKey() {
  return sessionStorage.getItem(KEY_STORAGE) || "";
}

export function setApiKey(key) {
  if (key) sessionStorage.setItem(KEY_STORAGE, key);
  else sessionStorage.removeItem(KEY_STORAGE);
}

export class ApiError extends Error {
  /** `problem`: the problem-details body ({status, title, detail, errors: [{field, message, type}]}). */
  constructor(problem) {
    super(problem.detail || problem.title || `HTTP ${problem.status}`);
    this.problem = problem;
  }

  /** One line per offending field: "field: message" (or the detail when no field is named). */
  lines() {
    const errors = this.problem.errors || [];
    if (!errors.length) return [`${this.problem.status} ${this.problem.title || ""}: ${this.message}`.trim()];
    return errors.map((e) => `${e.field || "body"}: ${e.message}`);
  }

  fields() {
    return (this.problem.errors || []).map((e) => e.field || "");
  }
}

/** fetch() the API; resolves to the Response when it is 2xx, throws ApiError otherwise. */
export async function call(path, { method = "GET", body, accept = "application/json", signal } = {}) {
  const headers = { Accept: accept };
  const key = apiKey();
  if (key) headers["X-API-Key"] = key;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  let response;
  try {
    response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body), signal });
  } catch (error) {
    if (error.name === "AbortError") throw error;
    throw new ApiError({ status: 0, title: "Network error", detail: `the server did not answer (${error.message})`, errors: [] });
  }
  if (response.ok) return response;
  let problem;
  try {
    problem = await response.json();
  } catch {
    problem = {};
  }
  throw new ApiError({ status: response.status, title: response.statusText, errors: [], ...problem });
}

export async function getJson(path, options) {
  return (await call(path, options)).json();
}

/** Resolver names and each one's parameter defaults, from the API's own OpenAPI document. */
export async function resolverCatalog() {
  const doc = await getJson("openapi.json");
  const schemas = doc.components.schemas;
  const deref = (ref) => schemas[ref.split("/").pop()];
  // A compare entry is a union discriminated on `resolver`: one mapping entry per resolver.
  const items = schemas.CompareRequest.properties.resolvers.items;
  const mapping = (items.$ref ? deref(items.$ref) : items).discriminator.mapping;
  const catalog = {};
  for (const [name, ref] of Object.entries(mapping)) {
    const block = deref(ref).properties[name];
    const blockRef = block && (block.$ref || (block.anyOf || []).map((s) => s.$ref).find(Boolean));
    const defaults = {};
    if (blockRef) {
      for (const [field, spec] of Object.entries(deref(blockRef).properties || {})) {
        if ("default" in spec) defaults[field] = spec.default;
      }
    }
    catalog[name] = { defaults, description: deref(ref).properties.resolver?.description || "" };
  }
  return catalog;
}
