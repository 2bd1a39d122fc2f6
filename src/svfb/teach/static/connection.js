// @ts-check
// The page's WebSocket to the server: it reconnects by itself, and every message the
// teacher sends waits for its acknowledgement (or its one-line refusal).
import { element } from "./dom.js";
import { state } from "./state.js";

/**
 * Show a one-line message to the teacher ("" clears it).
 * @param {string} text
 * @param {"info" | "warning" | "error"} [kind]
 */
export function say(text, kind = "info") {
  const box = element("message");
  box.textContent = text || "";
  box.className = text ? kind : "";
}

/**
 * Open the connection; `receive` gets every message the server sends, `lost` is called
 * each time the connection drops (the page turns its controls off until it is back).
 * @param {(message: import("./state.js").ServerMessage) => void} receive
 * @param {() => void} [lost]
 */
export function connect(receive, lost) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const was = state.lastRole ? `?was=${state.lastRole}` : "";
  const socket = new WebSocket(`${scheme}://${location.host}/ws${was}`);
  state.socket = socket;
  socket.onopen = () => { state.retryDelay = 500; };
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    // The server may be restarting: try again by itself, a little slower each time. A
    // viewer waits a little longer, so that the teaching tab gets its role back.
    if (state.role) state.lastRole = state.role;
    const wasTeacher = state.lastRole === "teacher";
    state.role = null;
    state.pending.clear();
    document.body.dataset.role = "disconnected";
    say("Connection to the server lost; reconnecting… Every acknowledged signal is saved.", "error");
    if (lost) lost();
    setTimeout(() => connect(receive, lost), state.retryDelay + (wasTeacher ? 0 : 300));
    state.retryDelay = Math.min(state.retryDelay * 2, 5000);
  };
}

/**
 * Send one teacher message; its reply carries the id it is given here (returned; null
 * when nothing was sent, and the page says why).
 * @param {{type: string} & Record<string, unknown>} message
 * @returns {number | null}
 */
export function send(message) {
  const socket = state.socket;
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    say("Not connected to the server: nothing was sent.", "error");
    return null;
  }
  if (state.role !== "teacher") {
    say("This tab is a read-only view: the session is being taught in another tab.", "error");
    return null;
  }
  const id = state.nextId++;
  state.pending.add(id);
  document.body.dataset.busy = "true";
  element("saved").textContent = "saving…";
  socket.send(JSON.stringify({ ...message, id }));
  return id;
}
