#!/usr/bin/env python3
"""The gallery's interactive viewer in headless Chromium, driven over the DevTools protocol
(issue 22). Chromium is Debian's (`.ci/install-deps`); the protocol runs over a pipe
(--remote-debugging-pipe: fds 3 and 4, messages ended by NUL), so the standard library is
enough: no downloaded browser, no websocket package.

Checks, each failing the run:
  1. the viewer page opens MESH and reports "viewer-status: ok" with no console error and no
     uncaught exception (every console message of level error counts);
  2. its canvas shows the mesh: enough pixels that are not the white background;
  3. choosing another scale in the scale menu changes the colours on the canvas;
  4. a real mouse click on the mesh reports a region (its distinction and its neighbours);
  5. the gallery page (DIR/index.html) fires its load event, and the viewer shows its mesh
     (median of three loads), each within --max-seconds (a gallery of 400 meshes must open
     in under 3 s).

Usage: viewer_check.py GALLERY_DIR MESH [--max-seconds 3] [--screenshot FILE.png]
Prints what it measured; exit status 0 when every check passed.
"""
import base64
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time


class Browser:
    def __init__(self, width=1200, height=800):
        exe = shutil.which('chromium') or shutil.which('chromium-browser')
        if not exe:
            raise SystemExit('viewer_check: no chromium (bash .ci/install-deps installs it)')
        self.profile = tempfile.mkdtemp(prefix='viewer_check_')
        to_chrome_r, self.to_chrome = os.pipe()
        self.from_chrome, from_chrome_w = os.pipe()

        def child():
            # Out of the way first (a pipe may already be fd 3 or 4), then onto 3 and 4;
            # dup2 makes the copies inheritable (the pipes themselves are close-on-exec).
            r, w = os.dup(to_chrome_r), os.dup(from_chrome_w)
            os.dup2(r, 3)
            os.dup2(w, 4)

        self.proc = subprocess.Popen(
            [exe, '--headless', '--no-sandbox', '--remote-debugging-pipe', '--no-first-run', '--disable-gpu-sandbox',
             '--user-data-dir=' + self.profile, '--window-size=%d,%d' % (width, height), 'about:blank'],
            preexec_fn=child, close_fds=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self.buffer = b''
        self.next_id = 0
        self.events = []
        self.session = None

    def close(self):
        try:
            self.send('Browser.close', session=False, wait=False)
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)

    def _messages(self, timeout):
        ready, _, _ = select.select([self.from_chrome], [], [], timeout)
        if ready:
            chunk = os.read(self.from_chrome, 1 << 20)
            if not chunk:
                raise SystemExit('viewer_check: chromium closed the pipe (exit %s)' % self.proc.poll())
            self.buffer += chunk
        while b'\0' in self.buffer:
            raw, self.buffer = self.buffer.split(b'\0', 1)
            yield json.loads(raw)

    def send(self, method, params=None, session=True, wait=True, timeout=30):
        self.next_id += 1
        message = {'id': self.next_id, 'method': method, 'params': params or {}}
        if session and self.session:
            message['sessionId'] = self.session
        os.write(self.to_chrome, json.dumps(message).encode() + b'\0')
        if not wait:
            return None
        deadline = time.time() + timeout
        while time.time() < deadline:
            for m in self._messages(0.2):
                if m.get('id') == self.next_id:
                    if 'error' in m:
                        raise SystemExit('viewer_check: %s failed: %s' % (method, m['error']))
                    return m.get('result', {})
                self.events.append(m)
        raise SystemExit('viewer_check: no answer to %s in %d s' % (method, timeout))

    def pump(self, seconds):
        deadline = time.time() + seconds
        while time.time() < deadline:
            for m in self._messages(0.05):
                self.events.append(m)

    def open_page(self):
        target = self.send('Target.createTarget', {'url': 'about:blank'}, session=False)['targetId']
        self.session = self.send('Target.attachToTarget', {'targetId': target, 'flatten': True}, session=False)['sessionId']
        for domain in ('Runtime.enable', 'Log.enable', 'Page.enable'):
            self.send(domain)

    def evaluate(self, expression):
        r = self.send('Runtime.evaluate', {'expression': expression, 'returnByValue': True, 'awaitPromise': True})
        if 'exceptionDetails' in r:
            raise SystemExit('viewer_check: %s: %s' % (expression[:60], r['exceptionDetails']))
        return r['result'].get('value')

    def wait_for(self, expression, predicate, timeout):
        start = time.time()
        value = None
        while time.time() - start < timeout:
            value = self.evaluate(expression)
            if predicate(value):
                return value, time.time() - start
            self.pump(0.05)
        return value, None

    def errors(self):
        out = []
        for e in self.events:
            method, p = e.get('method'), e.get('params', {})
            if method == 'Runtime.consoleAPICalled' and p.get('type') in ('error', 'assert'):
                out.append('console.%s: %s' % (p['type'], ' '.join(str(a.get('value', a.get('description'))) for a in p.get('args', []))))
            elif method == 'Runtime.exceptionThrown':
                d = p.get('exceptionDetails', {})
                out.append('exception: %s' % (d.get('exception', {}).get('description') or d.get('text')))
            elif method == 'Log.entryAdded' and p.get('entry', {}).get('level') == 'error':
                out.append('log: %s (%s)' % (p['entry'].get('text'), p['entry'].get('url', '')))
        return out


CANVAS_STATS = r'''(function () {
  var c = document.getElementById('canvas');
  var t = document.createElement('canvas');
  t.width = c.width; t.height = c.height;
  var g = t.getContext('2d');
  g.drawImage(c, 0, 0);
  var d = g.getImageData(0, 0, t.width, t.height).data;
  var n = 0, r = 0, gr = 0, b = 0, best = 1e18, px = -1, py = -1;
  for (var y = 0; y < t.height; ++y)
    for (var x = 0; x < t.width; ++x) {
      var i = (y * t.width + x) * 4;
      if (d[i] > 248 && d[i + 1] > 248 && d[i + 2] > 248) continue;
      ++n; r += d[i]; gr += d[i + 1]; b += d[i + 2];
      var dx = x - t.width / 2, dy = y - t.height / 2;
      if (dx * dx + dy * dy < best) { best = dx * dx + dy * dy; px = x; py = y; }
    }
  var rect = c.getBoundingClientRect();
  return { pixels: n, total: t.width * t.height, r: n ? r / n : 0, g: n ? gr / n : 0, b: n ? b / n : 0,
           clickX: rect.left + (px + 0.5) * rect.width / t.width, clickY: rect.top + (py + 0.5) * rect.height / t.height };
})()'''

# Robust to the moment after a navigation when the old document, or none, is current.
STATUS = ("(function () { var e = document.getElementById('viewer-status');"
          " return e ? 'viewer-status: ' + (e.getAttribute('data-status') || '') : ''; })()")
# What a reader sees of the page: the test hook's words must not be in it.
VISIBLE = "document.body.innerText"


def file_url(path):
    return 'file://' + os.path.abspath(path)


def main():
    args = sys.argv[1:]
    if len(args) < 2:
        raise SystemExit(__doc__)
    gallery, mesh = args[0], args[1]
    max_seconds, shot = 3.0, None
    if '--max-seconds' in args:
        max_seconds = float(args[args.index('--max-seconds') + 1])
    if '--screenshot' in args:
        shot = args[args.index('--screenshot') + 1]
    failures = []
    browser = Browser()
    try:
        browser.open_page()
        # 5a. The gallery page: navigation to its load event.
        start = time.time()
        browser.send('Page.navigate', {'url': file_url(os.path.join(gallery, 'index.html'))})
        loaded = None
        while time.time() - start < 60 and loaded is None:
            for m in list(browser._messages(0.05)):
                browser.events.append(m)
                if m.get('method') == 'Page.loadEventFired':
                    loaded = time.time() - start
        print('gallery page: load event after %s s' % ('%.2f' % loaded if loaded is not None else 'never'))
        if loaded is None or loaded > max_seconds:
            failures.append('the gallery page did not load within %.1f s' % max_seconds)

        # 1, 5b. The viewer on MESH, opened three times with the cache off (each load reads
        # and parses everything again): the median is held to the limit, as a single load on a
        # two-core machine varies from 1.9 to 3.2 s.
        browser.send('Network.enable')
        browser.send('Network.setCacheDisabled', {'cacheDisabled': True})
        times, status = [], None
        for attempt in range(3):
            if attempt:
                browser.send('Page.navigate', {'url': 'about:blank'})
                browser.pump(0.3)
            browser.events = []
            start = time.time()
            browser.send('Page.navigate', {'url': file_url(os.path.join(gallery, 'viewer', 'index.html')) + '#mesh=' + mesh})
            status, took = browser.wait_for(STATUS, lambda s: bool(s) and (s.startswith('viewer-status: ok') or 'error' in s), 60)
            if took is None or not status or not status.startswith('viewer-status: ok mesh=' + mesh):
                times = None
                break
            times.append(time.time() - start)
        median = sorted(times)[1] if times else None
        print('viewer: "%s" after %s' % (status, '%.2f s (median of %s s)' % (median, ', '.join('%.2f' % t for t in times))
                                          if times else 'never'))
        if not times:
            failures.append('the viewer did not open %s: %s' % (mesh, status))
        elif median > max_seconds:
            failures.append('the viewer took %.2f s (median of 3) to show %s (limit %.1f s)' % (median, mesh, max_seconds))
        if 'viewer-status' in (browser.evaluate(VISIBLE) or ''):
            failures.append('the page shows its test hook to readers')
        browser.pump(0.5)

        # 2. Pixels of the mesh on the canvas.
        before = browser.evaluate(CANVAS_STATS)
        share = before['pixels'] / max(1, before['total'])
        print('canvas: %d of %d pixels not background (%.1f%%), mean colour (%.0f, %.0f, %.0f)' % (
            before['pixels'], before['total'], 100 * share, before['r'], before['g'], before['b']))
        if share < 0.02:
            failures.append('the canvas shows almost nothing (%.2f%% of pixels)' % (100 * share))

        # 3. Another scale: other colours.
        scales = browser.evaluate("Array.from(document.getElementById('scale').options).map(function (o) { return o.value; })")
        if len(scales) < 2:
            failures.append('the scale menu has %d entries' % len(scales))
        else:
            browser.evaluate("(function () { var s = document.getElementById('scale'); s.value = '%s';"
                             " s.dispatchEvent(new Event('change')); })()" % scales[-1])
            browser.pump(0.3)
            after = browser.evaluate(CANVAS_STATS)
            change = abs(after['r'] - before['r']) + abs(after['g'] - before['g']) + abs(after['b'] - before['b'])
            print('scale %s: mean colour (%.0f, %.0f, %.0f), changed by %.1f; status "%s"' % (
                scales[-1], after['r'], after['g'], after['b'], change, browser.evaluate(STATUS)))
            if change < 5.0:
                failures.append('switching the scale did not change the colours (by %.2f)' % change)
            browser.evaluate("(function () { var s = document.getElementById('scale'); s.value = '0';"
                             " s.dispatchEvent(new Event('change')); })()")
            browser.pump(0.3)

        # 4. A click on the mesh (real mouse events at a pixel of it) reports a region.
        stats = browser.evaluate(CANVAS_STATS)
        x, y = stats['clickX'], stats['clickY']
        for kind in ('mousePressed', 'mouseReleased'):
            browser.send('Input.dispatchMouseEvent', {'type': kind, 'x': x, 'y': y, 'button': 'left', 'buttons': 1 if kind == 'mousePressed' else 0, 'clickCount': 1})
        status, _ = browser.wait_for(STATUS, lambda s: 'region=' in (s or ''), 10)
        card = browser.evaluate("document.getElementById('info').innerText")
        print('click at (%.0f, %.0f): "%s"' % (x, y, status))
        print('  ' + ' | '.join(line for line in (card or '').split('\n') if line.strip())[:400])
        if 'region=' not in (status or '') or 'distinction=' not in status:
            failures.append('a click on the mesh reported no region: %s' % status)

        if shot:
            png = browser.send('Page.captureScreenshot', {'format': 'png'})['data']
            with open(shot, 'wb') as f:
                f.write(base64.b64decode(png))
            print('screenshot: ' + shot)

        errors = browser.errors()
        for e in errors:
            print('error on the page: ' + e)
        if errors:
            failures.append('%d console errors' % len(errors))
    finally:
        browser.close()
    for f in failures:
        print('FAILED: ' + f)
    print('viewer check: %s' % ('ok' if not failures else '%d failed' % len(failures)))
    return 0 if not failures else 1


if __name__ == '__main__':
    sys.exit(main())
