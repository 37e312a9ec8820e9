// The page's elements by id (index.html), and how the page writes and reads its controls.
export const $ = (id) => document.getElementById(id);

// Sets the inputs and selects inside `container` back to the values index.html gives them
// (anything typed into them is forgotten: showValue, below, writes them again).
export function resetControls(container) {
  for (const input of container.querySelectorAll('input')) {
    if (input.type === 'checkbox') input.checked = input.defaultChecked;
    else input.value = input.defaultValue;
    readAt.set(input, clock);
  }
  for (const select of container.querySelectorAll('select')) {
    const chosen = [...select.options].find((o) => o.defaultSelected) ?? select.options[0];
    select.value = chosen?.value ?? '';
  }
}

// Enables `el` or disables it with the reason in its tooltip (after what the control does, the
// title index.html gives it).
export function enable(el, on, reason) {
  el.dataset.help ??= el.title;
  el.disabled = !on;
  el.title = on || !reason ? el.dataset.help : `${el.dataset.help} — ${reason}`.replace(/^ — /, '');
}

// Shows only the fields of `type` inside `container`: each element with data-types (a
// space-separated list) is hidden unless `type` is one of them.
export function showFieldsFor(container, type) {
  for (const el of container.querySelectorAll('[data-types]'))
    el.hidden = !el.dataset.types.split(' ').includes(type);
}

// What the user types wins over what the page shows meanwhile (an answer arriving, a step
// selected, a state refresh such as a spectrum streaming in). The page writes a control's value
// for the state it shows through showValue, which leaves alone
//  - a number or text field being typed into: from the user's first change of it until the page
//    reads it for a request (readField: Enter, Tab, Apply, Smooth, a drag) or a fresh start
//    (resetControls), and while it has focus and has not been read since it got it;
//  - while an answer is applied (answering), any control the user changed since its request was
//    made (userChanges() then): what the user chose meanwhile, on its way or not yet sent, stays.
// A control set because the user set another one (the low-pass number with its slider, the
// band-reject indices of the bars clicked) is set with setByUser, as if the user had set it.
let clock = 0; // user changes and focus moves so far
const changedAt = new WeakMap(); // control → clock at the user's last change of it
const readAt = new WeakMap(); // field → clock when the page last read or reset it
const focusedAt = new WeakMap(); // field → clock when it last got focus
const TYPED = ['number', 'text'];
const typedField = (el) => el instanceof HTMLInputElement && TYPED.includes(el.type);
for (const type of ['input', 'change'])
  document.addEventListener(type, (event) => changedAt.set(event.target, ++clock), true);
document.addEventListener('focusin', (event) => focusedAt.set(event.target, ++clock), true);

// The moment a request is made from the controls, for answering.
export const userChanges = () => clock;
// Whether the user changed `el` after moment `at` (userChanges()).
export const changedSince = (el, at) => (changedAt.get(el) ?? 0) > at;

// Whether `el` holds what the user is typing (above).
function typing(el) {
  if (!typedField(el)) return false;
  const read = readAt.get(el) ?? 0;
  return changedSince(el, read) || (document.activeElement === el && focusedAt.get(el) > read);
}

let answerAt = null; // the moment the request of the answer being applied was made
// Runs apply() (an answer's step added or changed, and shown) for a request made at moment `at`.
export function answering(at, apply) {
  const outer = answerAt;
  answerAt = at;
  try {
    return apply();
  } finally {
    answerAt = outer;
  }
}

// Shows `value` in control `el` unless the user's own value stays (above); answers whether it did.
export function showValue(el, value) {
  if (typing(el) || (answerAt !== null && changedSince(el, answerAt))) return false;
  el.value = value;
  return true;
}

// The value of field `el` for a request: what the user typed is then applied (shown values may
// replace it again).
export function readField(el) {
  readAt.set(el, clock);
  return el.value;
}

// Sets `el` to `value` as the user's own change, applied (a request reads it at once).
export function setByUser(el, value) {
  el.value = value;
  changedAt.set(el, clock);
  readAt.set(el, clock);
}
