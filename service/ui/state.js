// The page's state <-> its query string <-> the /v1/compare body.
//
// Query string: one parameter per scenario field, by its wire name (robot, duration,
// control_period, stribeck_velocity, friction.mode, plant), and one `v` per variant whose value is
// that compare entry exactly as it goes on the wire, as JSON: {"resolver": "qp", "qp": {...},
// "label": "..."}. So a link is the request. `run=1` runs the compare once the page has loaded.
// A field left empty is not sent, and the server's default (the paper's scenario) applies.
// `mode=sweep` makes the run a sweep of the same variants over random goals, with its own fields
// (random.count, random.seed, random.goal_offset: the spec's `random` block).

/** Scenario fields the page edits: query/wire name -> how to read the text of its input. */
export const SCENARIO_FIELDS = {
  robot: String,
  duration: Number,
  control_period: Number,
  stribeck_velocity: Number,
  "friction.mode": String,
  plant: String,
};

/** The sweep's `random` block: wire name (after "random.") -> how to read its input. */
export const RANDOM_FIELDS = { count: Number, seed: Number, goal_offset: Number };

/** The compare run by /ui?run=1 and shown when the URL names no variant. */
export const DEFAULT_VARIANTS = [{ resolver: "pinv" }, { resolver: "qp" }];

/** The variant "Add plan variant" adds: the qp following a plan of the whole manoeuvre. */
export const PLAN_VARIANT = { resolver: "qp", label: "plan", qp: { sign_policy: "plan" } };

/**
 * State from a query string: {scenario: {name: text}, variants: [entry], run: bool}.
 * A `v` that is not a JSON object with a `resolver` is kept as an error message for the page.
 */
export function stateFromQuery(search) {
  const params = new URLSearchParams(search);
  const scenario = {};
  for (const name of Object.keys(SCENARIO_FIELDS)) {
    const value = params.get(name);
    if (value !== null && value !== "") scenario[name] = value;
  }
  const variants = [];
  const errors = [];
  params.getAll("v").forEach((text, i) => {
    try {
      const entry = JSON.parse(text);
      if (entry === null || typeof entry !== "object" || Array.isArray(entry) || typeof entry.resolver !== "string") {
        throw new Error("not an object with a 'resolver'");
      }
      variants.push(entry);
    } catch (error) {
      errors.push(`URL parameter v #${i + 1}: ${error.message}`);
    }
  });
  const random = {};
  for (const name of Object.keys(RANDOM_FIELDS)) {
    const value = params.get(`random.${name}`);
    if (value !== null && value !== "") random[name] = value;
  }
  return {
    scenario,
    variants: variants.length ? variants : DEFAULT_VARIANTS.map((v) => ({ ...v })),
    mode: params.get("mode") === "sweep" ? "sweep" : "compare",
    random,
    run: params.get("run") === "1",
    errors,
  };
}

/** The query string of a state (no `run`: a shared link shows the form; add run=1 to rerun). */
export function queryFromState({ scenario, variants, mode = "compare", random = {} }) {
  const params = new URLSearchParams();
  for (const name of Object.keys(SCENARIO_FIELDS)) {
    if (scenario[name] !== undefined && scenario[name] !== "") params.set(name, scenario[name]);
  }
  for (const entry of variants) params.append("v", JSON.stringify(entry));
  if (mode === "sweep") {
    params.set("mode", "sweep");
    for (const name of Object.keys(RANDOM_FIELDS)) {
      if (random[name] !== undefined && random[name] !== "") params.set(`random.${name}`, random[name]);
    }
  }
  return params.toString();
}

/** The sweep's `random` block of a state (typed; a text that is no number is sent as typed). */
export function randomBlock({ random = {} }) {
  const block = {};
  for (const name of Object.keys(RANDOM_FIELDS)) {
    const text = random[name];
    if (text === undefined || text === "") continue;
    block[name] = Number.isFinite(Number(text)) ? Number(text) : text;
  }
  return block;
}

/** The /v1/compare body of a state: scenario fields typed as the wire wants them, then the variants. */
export function compareBody({ scenario, variants }) {
  const body = {};
  for (const [name, read] of Object.entries(SCENARIO_FIELDS)) {
    const text = scenario[name];
    if (text === undefined || text === "") continue;
    // A number field that does not parse is sent as typed, so the API names it in its 422.
    const value = read === Number && Number.isFinite(Number(text)) ? Number(text) : text;
    const [head, tail] = name.split(".");
    if (tail) body[head] = { ...(body[head] || {}), [tail]: value };
    else body[head] = value;
  }
  body.resolvers = variants;
  return body;
}
