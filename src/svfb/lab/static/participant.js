// @ts-check
// A participant's study page: asks the server where they are, shows that step, sends answers.
// Everything the server sends is put into the page as text.

/**
 * @typedef {object} QuestionnaireItem  A scale item (with its anchors) or a form's question.
 * @property {string} id
 * @property {string} text
 * @property {[string, string]} [anchors]
 * @property {"text" | "number" | "choice"} [kind]
 * @property {boolean} [required]
 * @property {string[]} [options]
 * @property {number | null} [min]
 * @property {number | null} [max]
 *
 * @typedef {object} Questionnaire
 * @property {string} id
 * @property {string} title
 * @property {string} part
 * @property {"form" | string} [kind]
 * @property {number} low
 * @property {number} high
 * @property {QuestionnaireItem[]} items
 *
 * @typedef {object} StudyState  Where the participant is (api/state; svfb.lab.server).
 * @property {string} participant
 * @property {string} title
 * @property {number} conditions
 * @property {number} position
 * @property {"consent" | "start" | "teaching" | "questionnaire" | "declined" | "timeout" | "done"} step
 * @property {boolean} [practice]
 * @property {number} [condition]
 * @property {string} [text]
 * @property {string} [instructions]
 * @property {string} [condition_instructions]
 * @property {number | null} [time_limit]
 * @property {number} [session]
 * @property {number[]} [schedule]
 * @property {"object" | string} [start_word]
 * @property {boolean} [free_choice]
 * @property {number} [placed]
 * @property {number | null} [next_object]
 * @property {string | null} [next_label]
 * @property {number | null} [time_left]
 * @property {boolean} [time_up]
 * @property {string} [condition_id]
 * @property {Questionnaire} [questionnaire]
 * @property {string | null} [debrief]
 * @property {string | null} [code]
 * @property {string | null} [redirect]
 */

/** @param {string} id */
function $(id) {
  const found = document.getElementById(id);
  if (!found) throw new Error(`the page has no #${id}`);
  return found;
}
const STEPS = ["consent", "start", "teaching", "questionnaire", "declined", "timeout", "done"];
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

/** @param {unknown} error */
function messageOf(error) { return error instanceof Error ? error.message : String(error); }

// The personal link is the address the participant was sent to when they joined.
function showPersonalLink() {
  const token = new URLSearchParams(location.search).get("token");
  if (token) sessionStorage.setItem("svfb-link", `${location.origin}${location.pathname}?token=${encodeURIComponent(token)}`);
  const link = sessionStorage.getItem("svfb-link");
  $("personal-link").hidden = !link;
  if (link) $("link").textContent = link;
}

/** @param {StudyState} state */
function partLabel(state) {
  if (state.practice) return "Practice round (not counted)";
  return `Part ${(state.condition ?? 0) + 1} of ${state.conditions}`;
}

/** @param {number} seconds */
function minutes(seconds) {
  const s = Math.max(0, Math.round(seconds));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`;
}

/**
 * @param {string} section
 * @param {string | null | undefined} redirect
 */
function showRedirect(section, redirect) {
  const note = $(section).querySelector(".redirect-note");
  if (!(note instanceof HTMLElement)) return;
  note.hidden = !redirect;
  const link = note.querySelector(".redirect");
  if (redirect && link instanceof HTMLAnchorElement) link.href = redirect;
}

/** @param {StudyState} state */
function show(state) {
  page.current = state;
  document.body.dataset.step = state.step;
  $("title").textContent = state.title;
  for (const step of STEPS) $(step).hidden = step !== state.step;
  // After a decline or a timeout there is nothing to come back to by the personal link.
  if (state.step === "declined" || state.step === "timeout") $("personal-link").hidden = true;
  const n = state.conditions;
  // Only a part's start and its teaching say which part it is: before the first part (the
  // consent, a form) no part has begun, the practice round is none of the counted parts,
  // and the questionnaires name their own part.
  const inPart = state.step === "start" || state.step === "teaching";
  $("where").textContent = !inPart ? "" : state.practice ? "practice round" : `part ${Math.min(state.position + 1, n)} of ${n}`;
  if (state.step === "consent") $("consent-text").textContent = state.text ?? "";
  if (state.step === "start") showStart(state);
  if (state.step === "teaching") showTeaching(state);
  if (state.step === "questionnaire") drawQuestionnaire(state);
  if (state.step === "declined" || state.step === "timeout") showRedirect(state.step, state.redirect);
  if (state.step === "done") {
    $("debrief").textContent = state.debrief || "";
    $("code").textContent = state.code ?? "";
    showRedirect("done", state.redirect);
  }
  clearTimeout(page.polling);
  if (state.step === "teaching") page.polling = window.setTimeout(refresh, 1000);
}

/** @param {StudyState} state */
function showStart(state) {
  $("start-title").textContent = state.instructions ? "Instructions" : partLabel(state);
  $("instructions-text").textContent = state.instructions || "";
  $("condition-instructions").textContent = state.condition_instructions || "";
  const limit = state.time_limit ?? null;
  $("start-time-limit").hidden = limit === null;
  if (limit !== null) $("start-time-limit").textContent = `This part has a time limit of ${limit} minutes.`;
  $("begin").textContent = state.practice ? "begin the practice round" : `begin part ${(state.condition ?? 0) + 1}`;
}

/** @param {StudyState} state */
function showTeaching(state) {
  $("teaching-title").textContent = partLabel(state);
  const frame = $("console");
  if (frame instanceof HTMLIFrameElement && frame.dataset.session !== String(state.session)) {
    frame.dataset.session = String(state.session);
    frame.src = "console/";
  }
  const total = (state.schedule ?? []).length;
  const placed = state.placed ?? 0;
  const word = state.start_word === "object" ? "presentation" : "start";
  let next;
  if (placed >= total) next = `All ${total} ${word}s are done: press "I have finished this part" below.`;
  else if (state.free_choice) next = `Choose what to present (${word} ${placed + 1} of ${total}).`;
  else if (state.start_word === "object") next = `Next: put the ${state.next_label} on the table (${word} ${placed + 1} of ${total}).`;
  else next = `Next: start from ${state.next_label} (${word} ${placed + 1} of ${total}).`;
  $("next-object").textContent = next;
  $("next-object").dataset.next = state.next_object === null || state.next_object === undefined ? "" : String(state.next_object);
  const left = state.time_left ?? null;
  $("time-left").hidden = left === null;
  if (left !== null) {
    $("time-left").textContent = state.time_up ? "The time for this part is up." : `Time left: ${minutes(left)}`;
  }
}

/**
 * @param {HTMLElement} label
 * @param {string} text
 */
function anchored(label, text) {
  const span = document.createElement("span");
  span.className = "anchor";
  span.textContent = text;
  label.append(span);
}

/**
 * @param {Questionnaire} q
 * @param {QuestionnaireItem} item
 */
function scaleItem(q, item) {
  const field = document.createElement("fieldset");
  field.dataset.item = item.id;
  const legend = document.createElement("legend");
  legend.textContent = item.text;
  field.append(legend);
  const [low, high] = item.anchors ?? ["", ""];
  const row = document.createElement("div");
  row.className = "scale";
  anchored(row, low);
  if (q.high - q.low > 10) {
    // A slider with no answer until it is moved: its thumb is hidden and nothing is sent.
    const input = document.createElement("input");
    Object.assign(input, { type: "range", min: String(q.low), max: String(q.high), step: "5", name: item.id });
    input.dataset.moved = "false";
    input.setAttribute("aria-label", `${item.text} (${q.low} ${low}, ${q.high} ${high})`);
    input.setAttribute("aria-valuetext", "not answered yet");
    const output = document.createElement("output");
    output.textContent = "not answered yet";
    const moved = () => {
      input.dataset.moved = "true";
      output.textContent = input.value;
      input.setAttribute("aria-valuetext", input.value);
    };
    for (const kind of ["input", "change", "pointerup"]) input.addEventListener(kind, moved);
    row.append(input);
    anchored(row, high);
    field.append(row, output);
  } else {
    for (let v = q.low; v <= q.high; v++) {
      const label = document.createElement("label");
      const input = document.createElement("input");
      Object.assign(input, { type: "radio", name: item.id, value: String(v), required: true });
      input.setAttribute("aria-label", v === q.low ? `${v}, ${low}` : v === q.high ? `${v}, ${high}` : String(v));
      label.append(input, ` ${v}`);
      row.append(label);
    }
    anchored(row, high);
    field.append(row);
  }
  return field;
}

/** @param {QuestionnaireItem} item */
function formItem(item) {
  const field = document.createElement("fieldset");
  field.dataset.item = item.id;
  const legend = document.createElement("legend");
  legend.textContent = item.text + (item.required ? " (required)" : " (optional)");
  field.append(legend);
  const required = Boolean(item.required);
  if (item.kind === "choice") {
    for (const option of item.options ?? []) {
      const label = document.createElement("label");
      const input = document.createElement("input");
      Object.assign(input, { type: "radio", name: item.id, value: option, required });
      label.append(input, ` ${option}`);
      field.append(label);
    }
  } else if (item.kind === "text") {
    const input = document.createElement("textarea");
    input.name = item.id;
    input.required = required;
    input.setAttribute("aria-label", item.text);
    input.maxLength = 2000;
    input.rows = 3;
    field.append(input);
  } else {
    const input = document.createElement("input");
    input.name = item.id;
    input.required = required;
    input.setAttribute("aria-label", item.text);
    Object.assign(input, { type: "number", step: "1" });
    if (item.min !== null && item.min !== undefined) input.min = String(item.min);
    if (item.max !== null && item.max !== undefined) input.max = String(item.max);
    field.append(input);
  }
  return field;
}

/** @param {StudyState} state */
function drawQuestionnaire(state) {
  const q = state.questionnaire;
  if (!q) return;
  const form = $("questionnaire-form");
  if (form.dataset.key === `${q.id}/${state.condition_id}`) return;
  form.dataset.key = `${q.id}/${state.condition_id}`;
  $("questionnaire-part").textContent = q.part;
  $("questionnaire-title").textContent = q.title;
  // A form marks each item required or optional; every item of a scale is required.
  $("questionnaire-note").textContent = q.kind === "form"
    ? "Please answer every item marked required; nothing is filled in for you."
    : "Please answer every item; nothing is filled in for you.";
  form.replaceChildren(...q.items.map((item) => (q.kind === "form" ? formItem(item) : scaleItem(q, item))));
  const submit = document.createElement("button");
  submit.type = "submit";
  submit.id = "submit-answers";
  submit.textContent = "next";
  form.append(submit);
}

/**
 * @param {HTMLFormElement} form
 * @param {Questionnaire} q
 */
function collectAnswers(form, q) {
  /** @type {Record<string, number | string>} */
  const answers = {};
  /** @type {string[]} */
  const missing = [];
  for (const item of q.items) {
    const chosen = form.querySelector(`[name="${item.id}"]:checked`);
    const field = form.querySelector(`input[type=range][name="${item.id}"], input[type=number][name="${item.id}"], textarea[name="${item.id}"]`);
    /** @type {number | string | null} */
    let value = null;
    if (chosen instanceof HTMLInputElement) value = q.kind === "form" ? chosen.value : Number(chosen.value);
    else if (field instanceof HTMLInputElement && field.type === "range") value = field.dataset.moved === "true" ? Number(field.value) : null;
    else if ((field instanceof HTMLInputElement || field instanceof HTMLTextAreaElement) && field.value.trim() !== "") {
      value = field.type === "number" ? Number(field.value) : field.value;
    }
    const required = q.kind !== "form" || Boolean(item.required);
    form.querySelector(`fieldset[data-item="${item.id}"]`)?.classList.toggle("missing", value === null && required);
    if (value === null) { if (required) missing.push(item.id); } else answers[item.id] = value;
  }
  return { answers, missing };
}

async function refresh() {
  try { show(await call("api/state")); say(""); }
  catch (error) { say(messageOf(error)); page.polling = window.setTimeout(refresh, 2000); }
}

/**
 * @param {string} path
 * @param {object} body
 */
async function act(path, body) {
  try { show(await call(path, body)); say(""); }
  catch (error) { say(messageOf(error)); }
}

$("agree").addEventListener("click", () => act("api/consent", { agree: true }));
$("decline").addEventListener("click", () => act("api/consent", { agree: false }));
$("begin").addEventListener("click", () => act("api/start", { condition: page.current?.condition }));
$("questionnaire-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const current = page.current;
  const form = event.target;
  if (!current || !current.questionnaire || !(form instanceof HTMLFormElement)) return;
  const q = current.questionnaire;
  const { answers, missing } = collectAnswers(form, q);
  if (missing.length) {
    say(`Please answer every required item first (${missing.length} not answered yet).`);
    const first = form.querySelector("fieldset.missing input, fieldset.missing textarea");
    if (first instanceof HTMLElement) first.focus();
    return;
  }
  act("api/answers", { questionnaire: q.id, condition: current.condition_id, answers });
});
showPersonalLink();
refresh();
