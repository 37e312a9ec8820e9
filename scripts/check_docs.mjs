// Checks that the documents agree with the repository (CTest entry `docs_check`):
// - docs/architecture.md has its Mermaid diagram and names every folder that `git ls-files` holds,
//   down to three names deep (core/src/io, server/net), and no folder or file that is not there;
// - every relative link (and its #anchor) of every tracked Markdown file resolves to a tracked
//   file or folder (and a heading of the target);
// - README.md links every document in docs/.
//   node scripts/check_docs.mjs        (exit 0 when all hold; 77, CTest's skip, outside a checkout)
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), '..');
const depth = 3; // folders this many names deep (or fewer) need their line in architecture.md

let tracked;
try {
  tracked = execFileSync('git', ['ls-files', '-z'], { cwd: root, encoding: 'utf8' })
    .split('\0')
    .filter((f) => f && fs.existsSync(path.join(root, f))); // deleted but not yet committed: gone
} catch {
  console.log('docs_check: not a git checkout, nothing to compare with');
  process.exit(77);
}
const files = new Set(tracked);
const folders = new Set();
for (const f of tracked) {
  const parts = f.split('/');
  for (let i = 1; i < parts.length; i++) folders.add(parts.slice(0, i).join('/'));
}
const topFolders = new Set([...folders].filter((d) => !d.includes('/')));
const problems = [];

// Markdown outside fenced code blocks, with inline code kept (paths are written as code).
function prose(text) {
  let fenced = false;
  return text
    .split('\n')
    .map((line) => {
      if (/^\s*(```|~~~)/.test(line)) {
        fenced = !fenced;
        return '';
      }
      return fenced ? '' : line;
    })
    .join('\n');
}

// GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens, repeats numbered.
function anchors(file) {
  const seen = new Map();
  const result = new Set();
  for (const line of prose(fs.readFileSync(path.join(root, file), 'utf8')).split('\n')) {
    const m = /^#{1,6}\s+(.*?)\s*#*\s*$/.exec(line);
    if (!m) continue;
    const text = m[1].replace(/\[([^\]]*)\]\([^)]*\)/g, '$1').replace(/[`*]/g, '');
    const slug = text
      .toLowerCase()
      .replace(/[^\p{L}\p{N}\p{M} _-]/gu, '')
      .replace(/ /g, '-');
    const n = seen.get(slug) ?? 0;
    seen.set(slug, n + 1);
    result.add(n ? `${slug}-${n}` : slug);
  }
  return result;
}

// 1. docs/architecture.md as the map of the folders.
const mapFile = 'docs/architecture.md';
const map = fs.readFileSync(path.join(root, mapFile), 'utf8');
if (!/^```mermaid\s*$/m.test(map)) problems.push(`${mapFile}: no \`\`\`mermaid diagram`);
const named = new Set();
for (const [, code] of prose(map).matchAll(/`([^`\s]+)`/g)) {
  const name = code.replace(/^\.\//, '');
  const first = name.split('/')[0];
  // Paths only: a folder of the repository's top level first (`build/`, `lapmesh/error.h` are not).
  if (!name.includes('/') || !topFolders.has(first)) continue;
  const bare = name.replace(/\/$/, '');
  if (name.endsWith('/') ? !folders.has(bare) : !files.has(bare) && !folders.has(bare)) {
    problems.push(`${mapFile} names \`${name}\`, which the repository does not have`);
  }
  named.add(bare);
}
for (const d of [...folders].sort()) {
  if (d.split('/').length <= depth && !named.has(d)) {
    problems.push(`${mapFile} does not name the folder \`${d}/\``);
  }
}

// 2. Relative links of every tracked Markdown file.
const markdown = tracked.filter((f) => f.endsWith('.md') && !f.startsWith('node_modules/'));
const anchorCache = new Map();
for (const file of markdown) {
  const text = prose(fs.readFileSync(path.join(root, file), 'utf8')).replace(/`[^`\n]*`/g, '');
  for (const [, target] of text.matchAll(/\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)/g)) {
    if (/^[a-z][a-z0-9+.-]*:/i.test(target)) continue; // https:, mailto:
    const [rawPath, anchor] = target.split('#');
    const resolved = rawPath
      ? path.posix.normalize(path.posix.join(path.posix.dirname(file), decodeURI(rawPath)))
      : file;
    const bare = resolved.replace(/\/$/, '');
    if (!files.has(bare) && !folders.has(bare) && bare !== '.') {
      problems.push(`${file}: link to ${target}: no such file in the repository`);
      continue;
    }
    if (anchor && bare.endsWith('.md')) {
      if (!anchorCache.has(bare)) anchorCache.set(bare, anchors(bare));
      if (!anchorCache.get(bare).has(decodeURI(anchor))) {
        problems.push(`${file}: link to ${target}: ${bare} has no heading #${anchor}`);
      }
    }
  }
}

// 3. README.md links every document.
const readme = fs.readFileSync(path.join(root, 'README.md'), 'utf8');
for (const doc of tracked.filter((f) => /^docs\/[^/]+\.md$/.test(f))) {
  if (!readme.includes(`](${doc}`)) problems.push(`README.md does not link ${doc}`);
}

if (problems.length) {
  console.error(problems.join('\n'));
  console.error(`docs_check: ${problems.length} problem(s)`);
  process.exit(1);
}
console.log(
  `docs_check: ${mapFile} maps ${named.size} paths; ${markdown.length} Markdown files' links resolve`,
);
