// @ts-check
// A participant's study page: asks the server where they are, shows that step, sends answers.

/**
 * @typedef {object} Questionnaire
 * @property {string} id
 * @property {string} title
 * @property {number} low
 * @property {number} high
 * @property {[string, string] | null} anchors
 * @property {Array<{id: string, text: string}>} items
 *
 * @typedef {object} StudyState  Where the participant is (api/state; svfb.lab.server).
 * @property {string} participant
 * @property {string} title
 * @property {number} conditions
 * @property {number} position
 * @property {"consent" | "start" | "teaching" | "questionnaire" | "declined" | "done"} step
 * @property {string} [text]
 * @property {string} [instructions]
 * @property {number} [session]
 * @property {number[]} [schedule]
 * @property {number} [placed]
 * @property {number | null} [next_object]
 * @property {string | null} [next_label]
 * @property {string} [condition_id]
 * @property {Questionnaire} [questionnaire]
 * @property {string | null} [code]
 * @property {string | null} [redirect]
 */

/** @param {string} id */
function $(id) {
  const found = document.getElementById(id);
  if (!found) throw new Error(`the page has no #${id}`);
  return found;
}
const STEPS = ["consent", "start", "teaching", "questionnaire", "declined", "done"];
/** The page's state: the last step the server sent, and the next poll of it. */
const page = {
  /** @type {StudyState | null} */
  current: null,
  /** @type {number | undefined} */
  polling: undefined,
};

/**
 * @param {string} path
 * @param {object} [body]
 * @returns {Promise<StudyState>}
 */
async function call(path, body) {
  /** @type {RequestInit} */
  const options = body === undefined
    ? { credentials: "same-origin" }
    : { method: "POST", credentials: "same-origin", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const response = await fetch(path, options);
  const data = await response.json().catch(() => ({ error: `the server answered ${response.status}` }));
  if (!response.ok) throw new Error(data.error || `the server answered ${response.status}`);
  return data;
}

/** @param {string} text */
function say(text) { $("message").textContent = text || ""; }

/** @param {StudyState} state */
function show(state) {
  page.current = state;
  document.body.dataset.step = state.step;
  $("title").textContent = state.title;
  for (const step of STEPS) $(step).hidden = step !== state.step;
  const n = state.conditions;
  $("where").textContent = state.step === "done" ? "complete" : `part ${Math.min(state.position + 1, n)} of ${n}`;
  if (state.step === "consent") $("consent-text").textContent = state.text ?? "";
  if (state.step === "start") {
    $("start-title").textContent = state.position === 0 ? "Instructions" : `Part ${state.position + 1} of ${n}`;
    $("instructions-text").textContent = state.instructions ?? "";
    $("begin").textContent = state.position === 0 ? "begin" : `begin part ${state.position + 1}`;
  }
  if (state.step === "teaching") {
    const frame = $("console");
    if (frame instanceof HTMLIFrameElement && frame.dataset.session !== String(state.session)) {
      frame.dataset.session = String(state.session);
      frame.src = "console/";
    }
    const presentations = (state.schedule ?? []).length;
    $("next-object").textContent = state.next_label === null
      ? `All ${presentations} presentations are done: end the session in the console.`
      : `Next: put the ${state.next_label} on z2 (presentation ${(state.placed ?? 0) + 1} of ${presentations}).`;
    $("next-object").dataset.next = state.next_object === null || state.next_object === undefined ? "" : String(state.next_object);
  }
  if (state.step === "questionnaire") drawQuestionnaire(state);
  if (state.step === "done") {
    $("code").textContent = state.code ?? "";
    $("redirect-note").hidden = !state.redirect;
    const link = $("redirect");
    if (state.redirect && link instanceof HTMLAnchorElement) link.href = state.redirect;
  }
  clearTimeout(page.polling);
  if (state.step === "teaching") page.polling = window.setTimeout(refresh, 1000);
}

/** @param {StudyState} state */
function drawQuestionnaire(state) {
  const q = state.questionnaire;
  if (!q) return;
  const form = $("questionnaire-form");
  if (form.dataset.key === `${q.id}/${state.condition_id}`) return;
  form.dataset.key = `${q.id}/${state.condition_id}`;
  $("questionnaire-title").textContent = q.title;
  const wide = q.high - q.low > 10;
  form.replaceChildren();
  for (const item of q.items) {
    const field = document.createElement("fieldset");
    field.dataset.item = item.id;
    const legend = document.createElement("legend");
    legend.textContent = item.text;
    field.append(legend);
    if (wide) {
      const input = document.createElement("input");
      Object.assign(input, { type: "range", min: q.low, max: q.high, step: 5, name: item.id, value: String(Math.round((q.low + q.high) / 2)) });
      input.setAttribute("aria-label", item.text);
      field.append(`${q.low} `, input, ` ${q.high}`);
    } else {
      for (let v = q.low; v <= q.high; v++) {
        const label = document.createElement("label");
        const input = document.createElement("input");
        Object.assign(input, { type: "radio", name: item.id, value: String(v), required: true });
        label.append(input, ` ${v}`);
        field.append(label);
      }
      if (q.anchors) field.append(document.createElement("br"), `${q.low}: ${q.anchors[0]}; ${q.high}: ${q.anchors[1]}`);
    }
    form.append(field);
  }
  const submit = document.createElement("button");
  submit.type = "submit";
  submit.id = "submit-answers";
  submit.textContent = "next";
  form.append(submit);
}

async function refresh() {
  try { show(await call("api/state")); say(""); }
  catch (error) { say(error instanceof Error ? error.message : String(error)); page.polling = window.setTimeout(refresh, 2000); }
}

/**
 * @param {string} path
 * @param {object} body
 */
async function act(path, body) {
  try { show(await call(path, body)); say(""); }
  catch (error) { say(error instanceof Error ? error.message : String(error)); }
}

$("agree").addEventListener("click", () => act("api/consent", { agree: true }));
$("decline").addEventListener("click", () => act("api/consent", { agree: false }));
$("begin").addEventListener("click", () => act("api/start", { condition: page.current?.position }));
$("questionnaire-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const current = page.current;
  const form = event.target;
  if (!current || !current.questionnaire || !(form instanceof HTMLFormElement)) return;
  /** @type {Record<string, number>} */
  const answers = {};
  for (const item of current.questionnaire.items) {
    const chosen = form.querySelector(`[name="${item.id}"]:checked, input[type=range][name="${item.id}"]`);
    if (chosen instanceof HTMLInputElement) answers[item.id] = Number(chosen.value);
  }
  act("api/answers", { questionnaire: current.questionnaire.id, condition: current.condition_id, answers });
});
refresh();
