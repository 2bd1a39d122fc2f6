// @ts-check
// The admin page: every participant's live progress and the completions per row, refreshed
// every two seconds; a participant who lost their personal link can be given a new one.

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
 * @property {number} row
 * @property {string | null} platform_id
 * @property {boolean} repeated_platform_id
 */

/**
 * @typedef {object} RowBalance  One row of the balance table: who holds it and how they ended.
 * @property {number} row
 * @property {string[]} conditions
 * @property {number} completed
 * @property {number} under_way
 * @property {number} declined
 * @property {number} timed_out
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

/** @param {string} id */
function tableBody(id) {
  const table = $(id);
  if (!(table instanceof HTMLTableElement)) throw new Error(`#${id} is not a table`);
  return table.tBodies[0];
}

/** @param {string} participant */
async function newLink(participant) {
  if (!confirm(`A new personal link for ${participant}? Their old link stops working.`)) return;
  try {
    const response = await fetch(`api/link/${encodeURIComponent(participant)}`, { method: "POST", credentials: "same-origin" });
    /** @type {{link: string, error?: string}} */
    const data = await response.json();
    if (!response.ok) throw new Error(data.error || `the server answered ${response.status}`);
    $("new-link").hidden = false;
    $("new-link-who").textContent = participant;
    $("new-link-url").textContent = `${location.origin}${data.link}`;
  } catch (error) {
    $("message").textContent = error instanceof Error ? error.message : String(error);
  }
}

/** @param {ParticipantProgress} p */
function participantRow(p) {
  const row = document.createElement("tr");
  row.dataset.participant = p.participant;
  const part = `${Math.min(p.position + 1, p.conditions.length)} of ${p.conditions.length}`;
  const shown = p.presentations === null ? null : `${p.placed} of ${p.presentations}`;
  const platform = p.platform_id === null ? null : p.platform_id + (p.repeated_platform_id ? " (joined more than once)" : "");
  const action = document.createElement("td");
  const button = document.createElement("button");
  button.type = "button";
  button.textContent = "new link";
  button.addEventListener("click", () => newLink(p.participant));
  action.append(button);
  row.append(cell(p.participant), cell(platform), cell(p.state), cell(p.row + 1), cell(part), cell(p.condition), cell(shown), cell(p.steps), cell(p.code), action);
  return row;
}

/** @param {RowBalance} r */
function balanceRow(r) {
  const row = document.createElement("tr");
  row.append(cell(r.row + 1), cell(r.conditions.join(", ")), cell(r.completed), cell(r.under_way), cell(r.declined), cell(r.timed_out));
  return row;
}

async function refresh() {
  try {
    const response = await fetch("api/progress", { credentials: "same-origin" });
    /** @type {{title: string, participants: ParticipantProgress[], rows: RowBalance[], withdrawals: number, error?: string}} */
    const data = await response.json();
    if (!response.ok) throw new Error(data.error || `the server answered ${response.status}`);
    $("title").textContent = `${data.title}: participants`;
    tableBody("participants").replaceChildren(...data.participants.map(participantRow));
    tableBody("rows").replaceChildren(...data.rows.map(balanceRow));
    $("withdrawals").textContent = `Withdrawals so far: ${data.withdrawals}.`;
    $("updated").textContent = `${data.participants.length} participants; updated ${new Date().toLocaleTimeString()}`;
    $("message").textContent = "";
  } catch (error) {
    $("message").textContent = error instanceof Error ? error.message : String(error);
  }
  setTimeout(refresh, 2000);
}
refresh();
