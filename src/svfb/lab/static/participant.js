// A participant's study page: asks the server where they are, shows that step, sends answers.
// Everything the server sends is put into the page as text.
"use strict";

const $ = (id) => document.getElementById(id);
const STEPS = ["consent", "start", "teaching", "questionnaire", "declined", "timeout", "done"];
let current = null;
let polling = null;

async function call(path, body) {
  const options = body === undefined
    ? { credentials: "same-origin" }
    : { method: "POST", credentials: "same-origin", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const response = await fetch(path, options);
  const data = await response.json().catch(() => ({ error: `the server answered ${response.status}` }));
  if (!response.ok) throw new Error(data.error || `the server answered ${response.status}`);
  return data;
}

function say(text) { $("message").textContent = text || ""; }

// The personal link is the address the participant was sent to when they joined.
function showPersonalLink() {
  const token = new URLSearchParams(location.search).get("token");
  if (token) sessionStorage.setItem("svfb-link", `${location.origin}${location.pathname}?token=${encodeURIComponent(token)}`);
  const link = sessionStorage.getItem("svfb-link");
  $("personal-link").hidden = !link;
  if (link) $("link").textContent = link;
}

function partLabel(state) {
  if (state.practice) return "Practice round (not counted)";
  return `Part ${state.condition + 1} of ${state.conditions}`;
}

function minutes(seconds) {
  const s = Math.max(0, Math.round(seconds));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`;
}

function showRedirect(section, redirect) {
  const note = $(section).querySelector(".redirect-note");
  note.hidden = !redirect;
  if (redirect) note.querySelector(".redirect").href = redirect;
}

function show(state) {
  current = state;
  document.body.dataset.step = state.step;
  $("title").textContent = state.title;
  for (const step of STEPS) $(step).hidden = step !== state.step;
  const n = state.conditions;
  // The questionnaires name their own part; elsewhere the header says where the participant is.
  $("where").textContent = ["done", "declined", "timeout", "questionnaire"].includes(state.step) ? "" : `part ${Math.min(state.position + 1, n)} of ${n}`;
  if (state.step === "consent") $("consent-text").textContent = state.text;
  if (state.step === "start") showStart(state);
  if (state.step === "teaching") showTeaching(state);
  if (state.step === "questionnaire") drawQuestionnaire(state);
  if (state.step === "declined" || state.step === "timeout") showRedirect(state.step, state.redirect);
  if (state.step === "done") {
    $("debrief").textContent = state.debrief || "";
    $("code").textContent = state.code;
    showRedirect("done", state.redirect);
  }
  clearTimeout(polling);
  if (state.step === "teaching") polling = setTimeout(refresh, 1000);
}

function showStart(state) {
  $("start-title").textContent = state.instructions ? "Instructions" : partLabel(state);
  $("instructions-text").textContent = state.instructions || "";
  $("condition-instructions").textContent = state.condition_instructions || "";
  $("start-time-limit").hidden = state.time_limit === null;
  if (state.time_limit !== null) $("start-time-limit").textContent = `This part has a time limit of ${state.time_limit} minutes.`;
  $("begin").textContent = state.practice ? "begin the practice round" : `begin part ${state.condition + 1}`;
}

function showTeaching(state) {
  $("teaching-title").textContent = partLabel(state);
  const frame = $("console");
  if (frame.dataset.session !== String(state.session)) {
    frame.dataset.session = String(state.session);
    frame.src = "console/";
  }
  const total = state.schedule.length;
  const word = state.start_word === "object" ? "presentation" : "start";
  let next;
  if (state.placed >= total) next = `All ${total} ${word}s are done: end the session in the console.`;
  else if (state.free_choice) next = `Choose what to present (${word} ${state.placed + 1} of ${total}).`;
  else if (state.start_word === "object") next = `Next: put the ${state.next_label} on the table (${word} ${state.placed + 1} of ${total}).`;
  else next = `Next: start from ${state.next_label} (${word} ${state.placed + 1} of ${total}).`;
  $("next-object").textContent = next;
  $("next-object").dataset.next = state.next_object === null ? "" : String(state.next_object);
  $("time-left").hidden = state.time_left === null;
  if (state.time_left !== null) {
    $("time-left").textContent = state.time_up ? "The time for this part is up." : `Time left: ${minutes(state.time_left)}`;
  }
}

function anchored(label, text) {
  const span = document.createElement("span");
  span.className = "anchor";
  span.textContent = text;
  label.append(span);
}

function scaleItem(q, item) {
  const field = document.createElement("fieldset");
  field.dataset.item = item.id;
  const legend = document.createElement("legend");
  legend.textContent = item.text;
  field.append(legend);
  const [low, high] = item.anchors;
  const row = document.createElement("div");
  row.className = "scale";
  anchored(row, low);
  if (q.high - q.low > 10) {
    // A slider with no answer until it is moved: its thumb is hidden and nothing is sent.
    const input = document.createElement("input");
    Object.assign(input, { type: "range", min: q.low, max: q.high, step: 5, name: item.id });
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
      Object.assign(input, { type: "radio", name: item.id, value: v, required: true });
      input.setAttribute("aria-label", v === q.low ? `${v}, ${low}` : v === q.high ? `${v}, ${high}` : String(v));
      label.append(input, ` ${v}`);
      row.append(label);
    }
    anchored(row, high);
    field.append(row);
  }
  return field;
}

function formItem(item) {
  const field = document.createElement("fieldset");
  field.dataset.item = item.id;
  const legend = document.createElement("legend");
  legend.textContent = item.text + (item.required ? " (required)" : " (optional)");
  field.append(legend);
  if (item.kind === "choice") {
    for (const option of item.options) {
      const label = document.createElement("label");
      const input = document.createElement("input");
      Object.assign(input, { type: "radio", name: item.id, value: option, required: item.required });
      label.append(input, ` ${option}`);
      field.append(label);
    }
  } else {
    const input = document.createElement(item.kind === "text" ? "textarea" : "input");
    input.name = item.id;
    input.required = item.required;
    input.setAttribute("aria-label", item.text);
    if (item.kind === "number") {
      Object.assign(input, { type: "number", step: 1 });
      if (item.min !== null) input.min = item.min;
      if (item.max !== null) input.max = item.max;
    } else {
      input.maxLength = 2000;
      input.rows = 3;
    }
    field.append(input);
  }
  return field;
}

function drawQuestionnaire(state) {
  const q = state.questionnaire;
  const form = $("questionnaire-form");
  if (form.dataset.key === `${q.id}/${state.condition_id}`) return;
  form.dataset.key = `${q.id}/${state.condition_id}`;
  $("questionnaire-part").textContent = q.part;
  $("questionnaire-title").textContent = q.title;
  form.replaceChildren(...q.items.map((item) => (q.kind === "form" ? formItem(item) : scaleItem(q, item))));
  const submit = document.createElement("button");
  submit.type = "submit";
  submit.id = "submit-answers";
  submit.textContent = "next";
  form.append(submit);
}

function collectAnswers(form, q) {
  const answers = {};
  const missing = [];
  for (const item of q.items) {
    const chosen = form.querySelector(`[name="${item.id}"]:checked`);
    const field = form.querySelector(`input[type=range][name="${item.id}"], input[type=number][name="${item.id}"], textarea[name="${item.id}"]`);
    let value = null;
    if (chosen) value = q.kind === "form" ? chosen.value : Number(chosen.value);
    else if (field && field.type === "range") value = field.dataset.moved === "true" ? Number(field.value) : null;
    else if (field && field.value.trim() !== "") value = field.type === "number" ? Number(field.value) : field.value;
    const required = q.kind !== "form" || item.required;
    form.querySelector(`fieldset[data-item="${item.id}"]`).classList.toggle("missing", value === null && required);
    if (value === null) { if (required) missing.push(item.id); } else answers[item.id] = value;
  }
  return { answers, missing };
}

async function refresh() {
  try { show(await call("api/state")); say(""); }
  catch (error) { say(error.message); polling = setTimeout(refresh, 2000); }
}

async function act(path, body) {
  try { show(await call(path, body)); say(""); }
  catch (error) { say(error.message); }
}

$("agree").addEventListener("click", () => act("api/consent", { agree: true }));
$("decline").addEventListener("click", () => act("api/consent", { agree: false }));
$("begin").addEventListener("click", () => act("api/start", { condition: current.condition }));
$("questionnaire-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const q = current.questionnaire;
  const { answers, missing } = collectAnswers(event.target, q);
  if (missing.length) {
    say(`Please answer every required item first (${missing.length} not answered yet).`);
    event.target.querySelector("fieldset.missing input, fieldset.missing textarea")?.focus();
    return;
  }
  act("api/answers", { questionnaire: q.id, condition: current.condition_id, answers });
});
showPersonalLink();
refresh();
