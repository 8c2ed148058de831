#!/usr/bin/env python3
"""The README and docs/ say only what is true of the repository and the CLI (issue 21).

1. Every relative link and image in README.md, docs/*.md and the other Markdown pages they
   reach (sql/README.md, ARCHITECTURE.md, tests/fuzz/README.md) resolves: the file or folder
   exists, an image is a PNG/JPEG/SVG file with its signature, and a `#anchor` names a heading
   of the target page (GitHub's heading ids).
2. Every command of the README's tour ("A tour of the commands") is a subcommand of the
   `distinct` (or `distinct-mpi`) binary, and every option it uses is one of that
   subcommand's options, as `--help` lists them; every subcommand has an example in the tour.
3. The full reference (docs/commands.md's usage block) names only real options of each
   subcommand.

Usage: docs_check.py SOURCE_DIR DISTINCT [DISTINCT_MPI]. Standard library only.
"""
import os
import re
import shlex
import subprocess
import sys

FENCE = re.compile(r'^\s*```')
LINK = re.compile(r'(!?)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)')
HTML_REF = re.compile(r'<(?:img|a)\s[^>]*?(?:src|href)="([^"]+)"', re.I)
SIGNATURES = {'.png': b'\x89PNG\r\n\x1a\n', '.jpg': b'\xff\xd8\xff', '.jpeg': b'\xff\xd8\xff'}

errors = []


def fail(where, message):
    errors.append('%s: %s' % (where, message))


def prose_lines(text):
    """(line number, line) outside fenced code blocks, inline code spans blanked."""
    inside = False
    for number, line in enumerate(text.split('\n'), 1):
        if FENCE.match(line):
            inside = not inside
            continue
        if not inside:
            yield number, re.sub(r'`[^`]*`', lambda m: ' ' * len(m.group(0)), line)


def slug(heading):
    """GitHub's id of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r'`([^`]*)`', r'\1', heading.strip())
    text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', text)
    text = text.lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(path):
    ids, seen = set(), {}
    inside = False
    for line in open(path, encoding='utf-8').read().split('\n'):
        if FENCE.match(line):
            inside = not inside
            continue
        m = None if inside else re.match(r'^#{1,6}\s+(.*?)\s*#*\s*$', line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            ids.add(base if n == 0 else '%s-%d' % (base, n))
    return ids


def check_links(root, page, queue):
    where = os.path.relpath(page, root)
    text = open(page, encoding='utf-8').read()
    for number, line in prose_lines(text):
        refs = [(m.group(1) == '!', m.group(3)) for m in LINK.finditer(line)]
        refs += [(m.group(0).lower().startswith('<img'), m.group(1)) for m in HTML_REF.finditer(line)]
        for is_image, target in refs:
            if re.match(r'^[a-z][a-z0-9+.-]*:', target, re.I):
                continue  # http:, https:, mailto: ...
            path, _, anchor = target.partition('#')
            resolved = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
            at = '%s:%d: %s' % (where, number, target)
            if not os.path.realpath(resolved).startswith(os.path.realpath(root) + os.sep):
                fail(at, 'points outside the repository')
                continue
            if not os.path.exists(resolved):
                fail(at, 'no such file or folder')
                continue
            if is_image:
                ext = os.path.splitext(resolved)[1].lower()
                head = open(resolved, 'rb').read(16) if os.path.isfile(resolved) else b''
                if ext == '.svg':
                    if b'<' not in head:
                        fail(at, 'not an SVG file')
                elif ext not in SIGNATURES or not head.startswith(SIGNATURES[ext]):
                    fail(at, 'not a PNG or JPEG image')
            if anchor:
                if not resolved.endswith('.md'):
                    fail(at, 'an anchor into a file that is not Markdown')
                elif anchor not in anchors(resolved):
                    fail(at, 'no heading with id "%s" in %s' % (anchor, os.path.relpath(resolved, root)))
            if resolved.endswith('.md') and os.path.isfile(resolved):
                queue.append(resolved)


def help_text(binary, *args, flag='--help'):
    run = subprocess.run([binary, *args, flag], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         universal_newlines=True, timeout=60)
    if run.returncode != 0:
        raise SystemExit('%s %s --help failed (%d):\n%s' % (binary, ' '.join(args), run.returncode, run.stdout))
    return run.stdout


def subcommands(binary):
    text = help_text(binary)
    names = text.split('Subcommands:', 1)[1] if 'Subcommands:' in text else ''
    return {m.group(1) for m in re.finditer(r'^  (\S+)', names, re.M)}


def options(binary, sub, cache={}):
    key = (binary, sub)
    if key not in cache:
        text = help_text(binary, sub)
        if '--help-research' in text:  # the research settings, listed apart (eval, query)
            text += help_text(binary, sub, flag='--help-research')
        found = set()
        for m in re.finditer(r'^  (-[^\s]+)', text, re.M):
            found.update(m.group(1).split(','))
        cache[key] = found
    return cache[key]


def section(text, heading):
    m = re.search(r'^## ' + re.escape(heading) + r'\s*$(.*?)(?=^## |\Z)', text, re.M | re.S)
    return m.group(1) if m else None


def code_lines(text):
    inside = False
    for line in text.split('\n'):
        if FENCE.match(line):
            inside = not inside
        elif inside:
            yield line


def check_tour(root, binaries):
    readme = open(os.path.join(root, 'README.md'), encoding='utf-8').read()
    tour = section(readme, 'A tour of the commands')
    if tour is None:
        fail('README.md', 'no section "A tour of the commands"')
        return
    shown = {name: set() for name in binaries}
    lines = [line for line in code_lines(tour) if line.strip() and not line.lstrip().startswith('#')]
    if not lines:
        fail('README.md tour', 'no commands')
    for line in lines:
        where = 'README.md tour: ' + line.split('  #')[0].strip()
        try:
            words = shlex.split(line, comments=True)
        except ValueError as e:
            fail(where, 'cannot be split as a shell command (%s)' % e)
            continue
        at = next((i for i, w in enumerate(words) if os.path.basename(w) in ('distinct', 'distinct-mpi')), None)
        if at is None or at + 1 >= len(words):
            fail(where, 'no `distinct SUBCOMMAND` in it')
            continue
        name, sub = os.path.basename(words[at]), words[at + 1]
        if name not in binaries:
            continue  # distinct-mpi where MPI was not found
        binary = binaries[name]
        if sub not in subcommands(binary):
            fail(where, '"%s" is not a subcommand of %s' % (sub, name))
            continue
        shown[name].add(sub)
        for word in words[at + 2:]:
            if word.startswith('-') and len(word) > 1 and not re.match(r'^-\d', word):
                option = word.split('=', 1)[0]
                if option not in options(binary, sub):
                    fail(where, '%s %s has no option %s' % (name, sub, option))
    for name, binary in binaries.items():
        for sub in sorted(subcommands(binary) - shown[name]):
            fail('README.md tour', 'no example of `%s %s`' % (name, sub))


def check_reference(root, binary):
    page = os.path.join(root, 'docs', 'commands.md')
    text = open(page, encoding='utf-8').read()
    known = subcommands(binary)
    current = None
    for line in code_lines(text):
        command = line.split(' #', 1)[0]
        m = re.match(r'^distinct\s+(\S+)', command)
        if m:
            current = m.group(1) if m.group(1) in known else None
            if current is None and not m.group(1).startswith('-'):
                fail('docs/commands.md: ' + command.strip(), '"%s" is not a subcommand' % m.group(1))
            rest = command[m.end():]
        elif current and re.match(r'^\s', command):
            rest = command
        else:
            current = None
            continue
        if current is None:
            continue
        for option in re.findall(r'(?<![\w-])(--?[a-zA-Z][\w-]*)', rest):
            if option not in options(binary, current):
                fail('docs/commands.md: ' + command.strip(), 'distinct %s has no option %s' % (current, option))


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    root = os.path.abspath(sys.argv[1])
    binaries = {'distinct': sys.argv[2]}
    if len(sys.argv) > 3 and sys.argv[3]:
        binaries['distinct-mpi'] = sys.argv[3]
    queue = [os.path.join(root, 'README.md')]
    queue += sorted(os.path.join(root, 'docs', f) for f in os.listdir(os.path.join(root, 'docs')) if f.endswith('.md'))
    done = set()
    while queue:
        page = os.path.normpath(queue.pop(0))
        if page not in done:
            done.add(page)
            check_links(root, page, queue)
    check_tour(root, binaries)
    check_reference(root, binaries['distinct'])
    if 'distinct-mpi' not in binaries:
        print('note: distinct-mpi is not built here (no MPI); its tour lines are not checked')
    for e in errors:
        print(e)
    print('%d pages checked, %d problems' % (len(done), len(errors)))
    return 1 if errors else 0


if __name__ == '__main__':
    sys.exit(main())
