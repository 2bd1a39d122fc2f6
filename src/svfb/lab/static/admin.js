// @ts-check
// The admin page: every participant's live progress, refreshed every two seconds.

/**
 * @typedef {object} ParticipantProgress  One row of api/progress.
 * @property {string} participant
 * @property {string} state
 * @property {number} position
 * @property {string[]} conditions
 * @property {string | null} condition
 * @property {number | null} presentations
 * @property {number} placed
 * @property {number | null} steps
 * @property {string | null} code
 */

/** @param {string} id */
function $(id) {
  const found = document.getElementById(id);
  if (!found) throw new Error(`the page has no #${id}`);
  return found;
}

/** @param {string | number | null | undefined} text */
function cell(text) {
  const td = document.createElement("td");
  td.textContent = text === null || text === undefined ? "–" : String(text);
  return td;
}

async function refresh() {
  try {
    const response = await fetch("api/progress", { credentials: "same-origin" });
    /** @type {{title: string, participants: ParticipantProgress[], error?: string}} */
    const data = await response.json();
    if (!response.ok) throw new Error(data.error || `the server answered ${response.status}`);
    $("title").textContent = `${data.title}: participants`;
    const table = $("participants");
    if (!(table instanceof HTMLTableElement)) throw new Error("#participants is not a table");
    const body = table.tBodies[0];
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
    $("message").textContent = error instanceof Error ? error.message : String(error);
  }
  setTimeout(refresh, 2000);
}
refresh();
