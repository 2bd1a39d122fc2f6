// @ts-check
// How the console's page modules reach the DOM: elements by id, and markup built only by
// the `html` template tag, which escapes every value put into it. Data goes into the page
// as text (textContent) or through `html`; nothing else assigns innerHTML.

/**
 * The element with this id; the page is broken without it, so its absence throws.
 * @param {string} id
 * @returns {HTMLElement}
 */
export function element(id) {
  const found = document.getElementById(id);
  if (!found) throw new Error(`the page has no #${id}`);
  return found;
}

/**
 * The element with this id, checked to be of `type` (an input, a dialog, a canvas ...).
 * @template {Element} T
 * @param {string} id
 * @param {new (...args: any[]) => T} type
 * @returns {T}
 */
export function elementOf(id, type) {
  const found = document.getElementById(id);
  if (!(found instanceof type)) throw new Error(`the page's #${id} is not a ${type.name}`);
  return found;
}

/** Markup built by {@link html}: every value in it was escaped, or is itself Markup. */
export class Markup {
  /** @param {string} text */
  constructor(text) {
    /** @readonly */
    this.text = text;
  }
}

/** @typedef {Markup | string | number | boolean | null | undefined | Array<Markup | string | number>} Value */

const ESCAPES = /** @type {Record<string, string>} */ ({
  "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;",
});

/**
 * A value as markup: Markup as it is, a list item by item, anything else escaped (safe in
 * text and in quoted attributes alike). null and undefined are empty.
 * @param {Value} value
 * @returns {string}
 */
function render(value) {
  if (value instanceof Markup) return value.text;
  if (Array.isArray(value)) return value.map(render).join("");
  if (value === null || value === undefined) return "";
  return String(value).replace(/[&<>"']/g, (c) => ESCAPES[c]);
}

/**
 * The one escaping helper: a template tag whose values are escaped unless they are Markup.
 * @param {TemplateStringsArray} strings
 * @param {...Value} values
 * @returns {Markup}
 */
export function html(strings, ...values) {
  let text = strings[0];
  values.forEach((value, i) => { text += render(value) + strings[i + 1]; });
  return new Markup(text);
}

/**
 * Replace an element's content by markup from {@link html}.
 * @param {Element} target
 * @param {Markup} markup
 */
export function setMarkup(target, markup) {
  target.innerHTML = markup.text;
}

/**
 * Fill `target` with the server's render of a text frame (ansi colours as `<mark>`), built
 * again from its text and its marks' class names only: nothing else of it reaches the page.
 * @param {Element} target
 * @param {string} serverHtml
 */
export function setTextFrame(target, serverHtml) {
  const parsed = new DOMParser().parseFromString(`<div>${serverHtml}</div>`, "text/html");
  const pre = document.createElement("pre");
  pre.className = "ansi";
  const source = parsed.body.firstElementChild;
  (source ? Array.from(source.childNodes) : []).forEach((node) => {
    if (node instanceof Element && node.tagName === "MARK") {
      const mark = document.createElement("mark");
      mark.className = node.className;
      mark.textContent = node.textContent;
      pre.append(mark);
    } else {
      pre.append(node.textContent || "");
    }
  });
  target.replaceChildren(pre);
}

/**
 * The HTML elements under `root` that match `selector`.
 * @param {string} selector
 * @param {ParentNode} [root]
 * @returns {HTMLElement[]}
 */
export function all(selector, root = document) {
  return Array.from(root.querySelectorAll(selector)).filter(
    /** @returns {found is HTMLElement} */ (found) => found instanceof HTMLElement);
}
