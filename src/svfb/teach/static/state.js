// @ts-check
// The console page's own state, in one place. The server (and its store) is the truth of
// the session: the page keeps its last view of it, and what the page itself must remember
// between views (its connection, its unacknowledged messages, what it has built).

/**
 * @typedef {object} ObjectInfo  One of the sorting task's objects.
 * @property {number} index
 * @property {string} type
 * @property {string} colour
 * @property {string} size
 * @property {string} label
 *
 * @typedef {object} SortingWorld  The sorting task's table.
 * @property {string} left_hand
 * @property {string} right_hand
 * @property {string} location
 * @property {boolean} photographed
 * @property {ObjectInfo} object
 *
 * @typedef {object} TaskWorld  Any other task's world state.
 * @property {number} index
 * @property {string} name
 *
 * @typedef {object} Perceived  What the robot perceives; the sorting task's fields only there.
 * @property {number} index
 * @property {string} name
 * @property {Array<[string, string]>} fields
 * @property {string} [left_hand]
 * @property {string} [right_hand]
 * @property {string} [location]
 * @property {string} [type]
 * @property {string | null} [colour]
 * @property {string | null} [size]
 *
 * @typedef {{kind: "sorting"}
 *   | {kind: "image", src: string}
 *   | {kind: "text", html: string}
 *   | {kind: "generic", state: string, actions: string[] | null, note?: string}} Frame
 *   A generic frame's note: why it stands in for the task's picture (which failed mid-session).
 *
 * @typedef {object} LastStep  The robot's latest act, and the feedback it got.
 * @property {number} trial
 * @property {number} state
 * @property {Perceived} perceived
 * @property {number} guidance
 * @property {number} recalled
 * @property {number} action
 * @property {string} action_name
 * @property {boolean} changed
 * @property {string} outcome
 * @property {number} [task_reward]  The researcher's page only.
 * @property {number | null} reward
 *
 * @typedef {object} Progress  One named start's trials.
 * @property {number} object
 * @property {string} label
 * @property {number} trials
 * @property {number} sorted
 * @property {boolean} alone
 *
 * @typedef {object} SummaryRow  One row of the session's Table I.
 * @property {string} key
 * @property {string} label
 * @property {number | string} session
 * @property {number | string | null} paper
 *
 * @typedef {object} StrokeGesture  A gesture the grounding has found, by its latest stroke.
 * @property {number} gesture
 * @property {number} strokes
 * @property {number} meaning
 * @property {Array<[number, number]>} thumbnail
 *
 * @typedef {object} StrokeReading  How the latest stroke was read.
 * @property {number} seq
 * @property {number} gesture
 * @property {number} now
 * @property {boolean} new
 * @property {Array<[number, number]>} thumbnail
 *
 * @typedef {object} Strokes  The strokes mode's part of the view.
 * @property {string} grounding
 * @property {StrokeGesture[]} gestures
 * @property {StrokeReading | null} last_reading
 * @property {Array<{index: number, name: string, points: Array<[number, number]>}>} stamps
 * @property {number} strokes_read
 *
 * @typedef {Array<Array<[number, number]>>} PosePicture  Each hand's 21 landmarks (x, y),
 *   from its palm's centre in palm radii, as a right hand: the pose as the grounding holds it.
 *
 * @typedef {object} CameraGesture  A group of hand poses the grounding has found.
 * @property {number} gesture
 * @property {number} poses
 * @property {number} meaning
 * @property {PosePicture} picture  its latest pose
 *
 * @typedef {object} Camera  The camera mode's part of the view.
 * @property {string} grounding
 * @property {CameraGesture[]} gestures
 * @property {{seq: number, gesture: number, now: number, new: boolean, picture: PosePicture} | null} last_reading
 * @property {{seq: number, value: number, gesture: string, start: number, time: number} | null} last_head
 * @property {number} poses_read
 *
 * @typedef {"object" | "guidance" | "feedback" | "ended"} Phase
 *
 * @typedef {object} View  What the server says the page shows (svfb.teach.live.LiveSession.view).
 * @property {"view"} type
 * @property {number} session
 * @property {string} learner
 * @property {string} condition
 * @property {boolean} picture
 * @property {number} gestures
 * @property {boolean} uses_guidance
 * @property {string[]} action_names
 * @property {{name: string, kind: string, spec: string, help: string, start_word: string}} task
 * @property {Array<{index: number, name: string}>} starts
 * @property {ObjectInfo[]} objects
 * @property {{pace: string, guidance_window: number, feedback_window: number}} pace
 * @property {Phase} phase
 * @property {SortingWorld | TaskWorld | null} world
 * @property {Frame | null} frame
 * @property {Perceived | null} perceived
 * @property {number | null} recalled
 * @property {LastStep | null} last
 * @property {string | null} last_outcome
 * @property {string | null} undoable
 * @property {{trial: number, steps: number, feedback: number, negative_feedback: number, guidance: number}} counters
 * @property {{guidance: number[], negative_feedback: number[]}} history
 * @property {{values: number[][], initial: number, meanings: number[]}} teaching
 * @property {Progress[]} progress
 * @property {boolean} learned
 * @property {boolean} ended
 * @property {{rows: SummaryRow[], trials: number, unfinished_trials: number, trials_text: string} | null} summary
 * @property {string} digest
 * @property {number | null} [deadline_in]
 * @property {string | null} [broken]
 * @property {{mode: string, page: string}} signals  The signal mode and its page module.
 * @property {Strokes} [strokes]  The strokes mode's gestures and readings.
 * @property {Camera} [camera]  The camera mode's pose gestures and what it saw.
 * @property {Audience} [audience]  Whom the page serves (svfb.teach.audience).
 *
 * @typedef {object} Audience  The researcher ("researcher"), or a participant and what the
 *   study's transparency shows them of the robot ("none" or "robot-screen").
 * @property {boolean} participant
 * @property {"researcher" | "none" | "robot-screen"} transparency
 * @property {string} instructions  The condition's own, shown in the guide.
 *
 * @typedef {{type: "welcome", role: "teacher" | "viewer", session: number, message: string | null}
 *   | View
 *   | {type: "ack", id: number, seq: number, kind: string}
 *   | {type: "error", id?: number | string, message: string}
 *   | {type: "digest", id: number, digest: string, steps: number}} ServerMessage
 *   What the server sends on the page's WebSocket (svfb.teach.server).
 *
 * @typedef {object} PageModule  A signal mode's page module (svfb.teach.modes): its input and panels.
 * @property {(view: View) => void} build  Build the mode's parts once per session.
 * @property {(view: View) => void} draw  Draw a view, after the console has drawn its own parts.
 * @property {string} [stylesheet]  Its stylesheet's address, linked before it builds.
 * @property {(id: number | string, message: string) => void} [refused]  A message the page
 *   sent (by its id) was refused with `message`: nothing of it was stored.
 */

/**
 * @typedef {object} ConsoleState
 * @property {View | null} view  The last view the server sent.
 * @property {string | null} role  "teacher" or "viewer" while connected, else null.
 * @property {string | null} lastRole  The role before the connection dropped.
 * @property {WebSocket | null} socket
 * @property {number} retryDelay  Milliseconds before the next reconnection attempt.
 * @property {number} nextId  The id of the next message sent.
 * @property {Set<number>} pending  Sent messages not yet acknowledged or refused.
 * @property {boolean} awaitingView  An acknowledgement came; its view has not yet.
 * @property {boolean} paceDirty  An unapplied choice in the pace form survives the next view.
 * @property {number | null} builtFor  The session the page's static parts were built for.
 * @property {number | null} summaryShownFor  The summary opens by itself once per session.
 * @property {number | undefined} countdownTimer
 * @property {Map<number, string>} undoing  Undo messages sent, with what they take back.
 * @property {boolean} guideDue  The guide opens once the page has drawn the next view.
 * @property {{url: string, module: PageModule, builtFor: number | null} | null} page
 *   The signal mode's page module once loaded, and the session it was built for.
 */

/** @type {ConsoleState} */
export const state = {
  view: null,
  role: null,
  lastRole: null,
  socket: null,
  retryDelay: 500,
  nextId: 1,
  pending: new Set(),
  awaitingView: false,
  paceDirty: false,
  builtFor: null,
  summaryShownFor: null,
  countdownTimer: undefined,
  undoing: new Map(),
  guideDue: false,
  page: null,
};
