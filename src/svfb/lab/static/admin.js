// The admin page: every participant's live progress, refreshed every two seconds.
"use strict";

const $ = (id) => document.getElementById(id);

function cell(text) {
  const td = document.createElement("td");
  td.textContent = text === null || text === undefined ? "–" : String(text);
  return td;
}

async function refresh() {
  try {
    const response = await fetch("api/progress", { credentials: "same-origin" });
    const data = await response.json();
    if (!response.ok) throw new Error(data.error || `the server answered ${response.status}`);
    $("title").textContent = `${data.title}: participants`;
    const body = $("participants").tBodies[0];
    body.replaceChildren(...data.participants.map((p) => {
      const row = document.createElement("tr");
      row.dataset.participant = p.participant;
      const part = `${Math.min(p.position + 1, p.conditions.length)} of ${p.conditions.length}`;
      const shown = p.presentations === null ? null : `${p.placed} of ${p.presentations}`;
      row.append(cell(p.participant), cell(p.state), cell(part), cell(p.condition), cell(shown), cell(p.steps), cell(p.code));
      return row;
    }));
    $("updated").textContent = `${data.participants.length} participants; updated ${new Date().toLocaleTimeString()}`;
    $("message").textContent = "";
  } catch (error) {
    $("message").textContent = error.message;
  }
  setTimeout(refresh, 2000);
}
refresh();
