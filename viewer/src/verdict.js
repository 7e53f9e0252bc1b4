// The verdict banner at the top of the report (issue 14): PASS (green), REFUSED (red: the safety
// gate failed, no program written, exit 3) or FORCED (amber: programs written with --force although
// the gate failed); then the violations by their program target names (p<routine>_<n>, as RAPID
// declares them), the part turns between regions and the plan's notes. From plan.json alone:
// `verdict`, `programs`, `safety`, `cell`, `turns`, `notes` (docs/plan-schema.md). Plans without a
// `verdict` (older versions) fall back on safety.ok; plans without either say so.

export const MAX_VIOLATIONS_SHOWN = 12;

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

/// The verdict of a plan: 'pass' | 'refused' | 'forced' | 'unknown'.
export function verdictOf(plan) {
  if (['pass', 'refused', 'forced'].includes(plan.verdict)) return plan.verdict;
  if (plan.safety && typeof plan.safety.ok === 'boolean') return plan.safety.ok ? 'pass' : 'refused';
  return 'unknown';
}

function headline(plan, verdict) {
  const programs = Array.isArray(plan.programs) ? plan.programs : null;
  const summary = plan.safety?.summary ? String(plan.safety.summary) : '';
  const folders = programs && programs.length ? programs.map((p) => `${p}/`).join(', ') : '';
  switch (verdict) {
    case 'pass':
      if (programs && !programs.length) return `Safety gate passed${summary ? ` (${summary})` : ''}; no robot program written (no robot calibration).`;
      return `Safety gate passed${summary ? ` (${summary})` : ''}.${folders ? ` Programs written: ${folders}` : ''}`;
    case 'refused':
      return `The safety gate failed${summary ? ` (${summary})` : ''}: no robot program written (exit code 3). Fix the plan, or --force writes the programs anyway.`;
    case 'forced':
      return `Programs written with --force although the safety gate failed${summary ? ` (${summary})` : ''}${folders ? `: ${folders}` : ''}. Check every violation before running them.`;
    default:
      return 'This plan.json carries no safety gate result.';
  }
}

export function renderVerdict(plan, box) {
  const verdict = verdictOf(plan);
  box.className = `verdict ${verdict}`;
  box.dataset.verdict = verdict;
  box.replaceChildren();
  const head = el('div', 'verdict-head');
  head.append(el('strong', 'verdict-word', { pass: 'PASS', refused: 'REFUSED', forced: 'FORCED', unknown: 'NO VERDICT' }[verdict]),
    el('span', 'verdict-text', headline(plan, verdict)));
  box.append(head);
  // robot.placement (issue 18): a nominal cell, not a measured one.
  if (plan.robot && plan.robot.not_calibrated) box.append(el('div', 'verdict-uncalibrated', String(plan.robot.not_calibrated)));

  const cols = el('div', 'verdict-cols');
  const list = (title, items, id) => {
    if (!items.length) return null;
    const d = el('div', 'verdict-list');
    d.id = id;
    d.append(el('h3', '', title));
    const ul = el('ul');
    for (const it of items) ul.append(it);
    d.append(ul);
    cols.append(d);
    return d;
  };

  const violations = Array.isArray(plan.safety?.violations) ? plan.safety.violations : [];
  const vItems = violations.slice(0, MAX_VIOLATIONS_SHOWN).map((v) => {
    const li = el('li');
    const name = v.target_name || (v.target !== undefined ? `#${v.target}` : '?');
    li.append(el('code', 'target-name', name), ` ${v.check ?? ''}: ${v.detail ?? ''}`);
    return li;
  });
  if (violations.length > MAX_VIOLATIONS_SHOWN)
    vItems.push(el('li', 'more', `${violations.length - MAX_VIOLATIONS_SHOWN} more in plan.json`));
  list(`Violations (${violations.length})`, vItems, 'verdict-violations');

  // How the cell runs it: who turns the part (operator, indexed or coordinated turntable), home moves.
  if (plan.cell && typeof plan.cell.description === 'string' && plan.cell.description)
    list('Cell', [el('li', '', plan.cell.description)], 'verdict-cell');

  const turns = Array.isArray(plan.turns) ? plan.turns : [];
  if (turns.length > 1 || turns.some((t) => Math.abs(t.turn_deg ?? 0) > 1e-9))
    list('Part turns', turns.map((t) => el('li', '', t.instruction ?? `${t.routine}: turn ${t.turn_deg} deg`)), 'verdict-turns');

  const notes = Array.isArray(plan.notes) ? plan.notes : [];
  list('Notes', notes.map((n) => el('li', '', String(n))), 'verdict-notes');
  if (cols.childElementCount) box.append(cols);
}
