// The viewer page's logic (viewer.html; cli/viewer.cpp writes the data it reads): a mesh
// coloured by its vertex map (paper Sec. 3.4) at the chosen scale, in the gallery's colour
// range, with its most distinctive regions as balls (Fig. 10); a click names the nearest of
// them, its distinction (Sec. 3.3) and the regions of other meshes nearest to it by descriptor
// distance. Data come as script files (data/index.js, data/MESH.js) calling
// distinctViewer.index() and distinctViewer.mesh(), because a page opened from file:// may
// not read files. Location hash: #mesh=NAME&scale=I&region=P.
(function () {
  'use strict';
  var V = (window.distinctViewer = {});
  var status = document.getElementById('viewer-status');
  var info = document.getElementById('info');
  var state = { index: null, mesh: null, scale: 0, region: -1, object: null, balls: [], pending: null };
  // The state a test reads, in an attribute out of sight; a reader sees only an error.
  function setStatus(text) {
    status.setAttribute('data-status', text);
    var error = text.indexOf('error') === 0;
    status.textContent = error ? 'Error: ' + text.slice(6) : '';
    status.hidden = !error;
  }
  window.addEventListener('error', function (e) { setStatus('error ' + (e.message || e)); });

  // ---- three.js scene ----
  var canvas = document.getElementById('canvas');
  var renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  var scene = new THREE.Scene();
  scene.background = new THREE.Color(0xffffff);
  var camera = new THREE.PerspectiveCamera(30, 1, 0.01, 1000);
  scene.add(camera);
  scene.add(new THREE.AmbientLight(0xffffff, 0.42));
  var light = new THREE.DirectionalLight(0xffffff, 0.72);
  light.position.set(-0.35, 0.45, 1);
  camera.add(light);  // a light beside the camera, as the PNG renders have
  var controls = new THREE.OrbitControls(camera, canvas);
  controls.addEventListener('change', draw);
  var raycaster = new THREE.Raycaster();

  function resize() {
    var w = canvas.clientWidth, h = canvas.clientHeight;
    if (!w || !h) return;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    draw();
  }
  function draw() { renderer.render(scene, camera); }
  window.addEventListener('resize', resize);

  // ---- colours: the engine's cool-to-warm control points, from index.js ----
  function colour(t, out) {
    var cp = state.index.colours, n = cp.length - 1;
    if (!(t === t)) { out[0] = 0.59; out[1] = 0.67; out[2] = 0.59; return out; }  // NaN: no value
    t = Math.min(1, Math.max(0, t)) * n;
    var i = Math.min(n - 1, Math.floor(t)), f = t - i, a = cp[i], b = cp[i + 1];
    for (var k = 0; k < 3; ++k) out[k] = ((1 - f) * a[k] + f * b[k]) / 255;
    return out;
  }
  function css(t) {
    var c = colour(t, [0, 0, 0]);
    return 'rgb(' + Math.round(c[0] * 255) + ',' + Math.round(c[1] * 255) + ',' + Math.round(c[2] * 255) + ')';
  }

  // ---- decoding a mesh file ----
  function bytes(base64) {
    var s = atob(base64), a = new Uint8Array(s.length);
    for (var i = 0; i < s.length; ++i) a[i] = s.charCodeAt(i);
    return a.buffer;
  }
  function decode(m) {
    var buf = bytes(m.data), n = m.vertices, t = m.triangles, off = 0;
    var q = new Uint16Array(buf, off, n * 3);
    off += n * 6;
    off = (off + 3) & ~3;
    var index = m.index32 ? new Uint32Array(buf, off, t * 3) : new Uint16Array(buf, off, t * 3);
    off += t * 3 * (m.index32 ? 4 : 2);
    var maps = new Uint8Array(buf, off, m.scales.length * n);
    var box = m.box, pos = new Float32Array(n * 3);
    for (var v = 0; v < n; ++v)
      for (var k = 0; k < 3; ++k) pos[v * 3 + k] = box[k] + (box[k + 3] - box[k]) * q[v * 3 + k] / 65535;
    return { positions: pos, index: index, maps: maps };
  }

  // ---- one mesh on screen ----
  function recolour() {
    var m = state.mesh, s = state.scale, n = m.vertices, range = m.ranges[s];
    var lo = range[0], hi = range[1], c = [0, 0, 0];
    var colours = state.object.geometry.getAttribute('color');
    for (var v = 0; v < n; ++v) {
      var b = m.decoded.maps[s * n + v];
      var value = b === 255 ? NaN : b / 254;
      colour(hi > lo ? (value - lo) / (hi - lo) : 0.5, c);
      colours.setXYZ(v, c[0], c[1], c[2]);
    }
    colours.needsUpdate = true;
    document.getElementById('lo').textContent = lo.toFixed(2);
    document.getElementById('hi').textContent = hi.toFixed(2);
    document.getElementById('range').textContent = '(' + state.index.range_caption + ')';
    var stops = [];
    for (var i = 0; i <= 8; ++i) stops.push(css(i / 8) + ' ' + (i * 12.5) + '%');
    document.getElementById('cbar').style.background = 'linear-gradient(90deg,' + stops.join(',') + ')';
    placeBalls();
    draw();
  }

  function placeBalls() {
    for (var i = 0; i < state.balls.length; ++i) scene.remove(state.balls[i]);
    state.balls = [];
    var m = state.mesh, regions = m.regions[state.scale], range = m.ranges[state.scale], c = [0, 0, 0];
    for (var r = 0; r < regions.length; ++r) {
      var g = regions[r];
      var selected = g.p === state.region;
      colour(range[1] > range[0] ? (g.s - range[0]) / (range[1] - range[0]) : 0.5, c);
      var ball = new THREE.Mesh(new THREE.SphereGeometry(m.radius * (selected ? 0.07 : 0.04), 20, 12),
                                new THREE.MeshLambertMaterial({ color: new THREE.Color(c[0], c[1], c[2]),
                                                                emissive: selected ? 0x333333 : 0x000000 }));
      ball.position.set(g.c[0], g.c[1], g.c[2]);
      ball.userData.region = g.p;
      scene.add(ball);
      state.balls.push(ball);
    }
    if (state.extra) {
      scene.remove(state.extra);
      state.extra = null;
    }
    if (state.region >= 0 && !regions.some(function (g) { return g.p === state.region; }) && state.pendingCentre) {
      // A region reached from another mesh's list that is not among this mesh's balls.
      var e = state.pendingCentre;
      state.extra = new THREE.Mesh(new THREE.SphereGeometry(m.radius * 0.07, 20, 12),
                                   new THREE.MeshLambertMaterial({ color: 0x222222 }));
      state.extra.position.set(e[0], e[1], e[2]);
      scene.add(state.extra);
    }
  }

  function show(m) {
    m.decoded = decode(m);
    state.mesh = m;
    if (state.object) {
      scene.remove(state.object);
      state.object.geometry.dispose();
    }
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(m.decoded.positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(m.vertices * 3), 3));
    geometry.setIndex(new THREE.BufferAttribute(m.decoded.index, 1));
    geometry.computeVertexNormals();
    state.object = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide }));
    scene.add(state.object);
    geometry.computeBoundingSphere();
    var bs = geometry.boundingSphere;
    m.radius = bs.radius;
    controls.target.copy(bs.center);
    camera.position.copy(bs.center).add(new THREE.Vector3(0.9, 0.6, 1.4).normalize().multiplyScalar(bs.radius * 4.2));
    camera.near = bs.radius * 0.05;
    camera.far = bs.radius * 20;
    camera.updateProjectionMatrix();
    controls.update();
    document.getElementById('title').innerHTML = '';
    var h = document.createElement('h3');
    h.textContent = m.name + ' (' + m['class'] + ')';
    document.getElementById('title').appendChild(h);
    document.getElementById('mesh').value = m.name;
    resize();
    recolour();
    if (state.region >= 0) describe(state.region);
    else info.textContent = '';
    setStatus('ok mesh=' + m.name + ' scale=' + m.scales[state.scale] + ' vertices=' + m.vertices + ' regions=' +
              m.regions[state.scale].length + (state.region >= 0 ? ' region=' + state.region : ''));
  }

  // ---- a region's card ----
  function describe(p) {
    var m = state.mesh, regions = m.regions[state.scale], g = null;
    for (var i = 0; i < regions.length; ++i) if (regions[i].p === p) g = regions[i];
    info.innerHTML = '';
    var head = document.createElement('p');
    if (!g) {
      head.textContent = 'region ' + p + ' (reached from another mesh; not among this mesh\'s most distinctive at scale ' +
                         m.scales[state.scale] + ')';
      info.appendChild(head);
      return null;
    }
    head.innerHTML = '<b>region ' + g.p + '</b>: distinction ' + g.s.toFixed(3) + ' at scale ' + m.scales[state.scale] +
                     ' (1: its nearest meshes are its own class)';
    info.appendChild(head);
    var table = document.createElement('table');
    var caption = document.createElement('p');
    caption.textContent = 'nearest regions in other meshes (descriptor distance):';
    info.appendChild(caption);
    g.nn.forEach(function (n) {
      var tr = document.createElement('tr');
      var a = document.createElement('a');
      a.textContent = n[0];
      a.href = '#mesh=' + encodeURIComponent(n[0]) + '&scale=' + state.scale + '&region=' + n[2] + '&at=' + n[4].join(',');
      var cells = [a, document.createTextNode(n[1]), document.createTextNode('region ' + n[2]),
                   document.createTextNode(n[3].toFixed(4))];
      cells.forEach(function (c) { var td = document.createElement('td'); td.appendChild(c); tr.appendChild(td); });
      if (n[1] === m['class']) tr.style.fontWeight = 'bold';
      table.appendChild(tr);
    });
    info.appendChild(table);
    return g;
  }

  function pick(clientX, clientY) {
    var rect = canvas.getBoundingClientRect();
    var ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    raycaster.setFromCamera(ndc, camera);
    var hits = raycaster.intersectObjects(state.balls.concat([state.object]), false);
    if (!hits.length) return;
    var m = state.mesh, regions = m.regions[state.scale], p = -1;
    if (hits[0].object.userData.region !== undefined) {
      p = hits[0].object.userData.region;
    } else {
      var best = Infinity, x = hits[0].point;
      regions.forEach(function (g) {
        var d = (g.c[0] - x.x) * (g.c[0] - x.x) + (g.c[1] - x.y) * (g.c[1] - x.y) + (g.c[2] - x.z) * (g.c[2] - x.z);
        if (d < best) { best = d; p = g.p; }
      });
    }
    if (p < 0) return;
    state.region = p;
    state.pendingCentre = null;
    placeBalls();
    draw();
    var g = describe(p);
    setStatus('ok mesh=' + m.name + ' scale=' + m.scales[state.scale] + ' vertices=' + m.vertices + ' regions=' +
              regions.length + ' region=' + p + (g ? ' distinction=' + g.s.toFixed(3) + ' neighbours=' + g.nn.length : ''));
  }
  var down = null;
  canvas.addEventListener('pointerdown', function (e) { down = [e.clientX, e.clientY]; });
  canvas.addEventListener('pointerup', function (e) {
    if (down && Math.abs(e.clientX - down[0]) + Math.abs(e.clientY - down[1]) < 5) pick(e.clientX, e.clientY);
    down = null;
  });

  // ---- navigation ----
  function parseHash() {
    var out = {};
    location.hash.replace(/^#/, '').split('&').forEach(function (kv) {
      var i = kv.indexOf('=');
      if (i > 0) out[kv.slice(0, i)] = decodeURIComponent(kv.slice(i + 1));
    });
    return out;
  }
  function open() {
    var h = parseHash(), idx = state.index;
    var name = h.mesh || idx.meshes[0].name, entry = null;
    idx.meshes.forEach(function (e) { if (e.name === name) entry = e; });
    if (!entry) { setStatus('error no mesh named ' + name); return; }
    state.scale = Math.min(idx.scales.length - 1, Math.max(0, parseInt(h.scale || '0', 10) || 0));
    document.getElementById('scale').value = String(state.scale);
    state.region = h.region !== undefined ? parseInt(h.region, 10) : -1;
    state.pendingCentre = h.at ? h.at.split(',').map(Number) : null;
    if (state.mesh && state.mesh.name === name) { show(state.mesh); return; }
    setStatus('loading ' + name);
    var script = document.createElement('script');
    script.src = 'data/' + entry.file;
    script.onerror = function () { setStatus('error cannot load data/' + entry.file); };
    document.head.appendChild(script);
  }
  V.mesh = function (m) { show(m); };
  V.index = function (idx) {
    state.index = idx;
    var meshSelect = document.getElementById('mesh'), scaleSelect = document.getElementById('scale');
    idx.meshes.forEach(function (e) {
      var o = document.createElement('option');
      o.value = e.name;
      o.textContent = e['class'] + ': ' + e.name;
      meshSelect.appendChild(o);
    });
    idx.scales.forEach(function (s, i) {
      var o = document.createElement('option');
      o.value = String(i);
      o.textContent = String(s);
      scaleSelect.appendChild(o);
    });
    meshSelect.addEventListener('change', function () { location.hash = 'mesh=' + encodeURIComponent(meshSelect.value); });
    scaleSelect.addEventListener('change', function () {
      state.scale = parseInt(scaleSelect.value, 10);
      if (!state.mesh) return;
      recolour();
      if (state.region >= 0) describe(state.region);
      setStatus('ok mesh=' + state.mesh.name + ' scale=' + state.mesh.scales[state.scale] + ' vertices=' +
                state.mesh.vertices + ' regions=' + state.mesh.regions[state.scale].length);
    });
    document.title = 'distinct viewer: ' + idx.database;
    window.addEventListener('hashchange', open);
    open();
  };
})();
