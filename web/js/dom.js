// The page's elements by id (index.html).
export const $ = (id) => document.getElementById(id);

// Sets the inputs and selects inside `container` back to the values index.html gives them.
export function resetControls(container) {
  for (const input of container.querySelectorAll('input')) {
    if (input.type === 'checkbox') input.checked = input.defaultChecked;
    else input.value = input.defaultValue;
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
