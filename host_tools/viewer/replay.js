// The replay page's script (inlined by `retro view`). It draws what the page's data says and computes no
// positions of its own: link frames, collision spheres and ellipsoid axes come from the C++ model.
// "#t=<s>" opens paused at that time (for screenshots); #retro-status reports errors and the camera.
(function () {
  'use strict';
  var errors = [];
  var status = document.getElementById('retro-status');
  function report(extra) {
    var s = { ok: errors.length === 0, errors: errors };
    if (extra) for (var k in extra) s[k] = extra[k];
    status.textContent = JSON.stringify(s);
    console.log('retro-status ' + status.textContent);  // headless checks read it from the browser log
    document.title = (s.ok ? 'retro-view ok' : 'retro-view error') + (extra && 't' in extra ? ' t=' + extra.t : '');
  }
  window.addEventListener('error', function (e) { errors.push(String(e.message)); report(); });
  var last = null, playTime = 0;

  var D = JSON.parse(document.getElementById('retro-data').textContent);
  var n = D.t.length;
  var canvas = document.getElementById('view');
  var renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: false, preserveDrawingBuffer: true });
  } catch (e) {
    errors.push('WebGL: ' + e.message);
    report();
    return;
  }
  renderer.setPixelRatio(1);
  var W = window.innerWidth, H = window.innerHeight;
  renderer.setSize(W, H);
  renderer.setClearColor(0xf2f2f0);

  var scene = new THREE.Scene();
  var camera = new THREE.PerspectiveCamera(40, W / H, 0.05, 50);
  camera.up.set(0, 0, 1);  // the robot base frame: z up
  camera.position.set(1.2, -4.6, 1.6);
  var target = new THREE.Vector3(1.3, 0.0, 0.85);
  camera.lookAt(target);
  var controls = new THREE.OrbitControls(camera, canvas);
  controls.target.copy(target);
  controls.update();

  var grid = new THREE.GridHelper(6, 24, 0xbbbbbb, 0xdddddd);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(1.5, 0, 0);
  scene.add(grid);
  scene.add(new THREE.AxesHelper(0.3));

  var armMat = new THREE.MeshBasicMaterial({ color: 0x1f5fd0 });
  var linkMat = new THREE.MeshBasicMaterial({ color: 0x1a4fb0 });
  var ballMat = new THREE.MeshBasicMaterial({ color: 0xff2a00 });
  var icMat = new THREE.MeshBasicMaterial({ color: 0x00a040 });
  var ellMat = new THREE.MeshBasicMaterial({ color: 0x00a040, transparent: true, opacity: 0.25, depthWrite: false });

  // the arm: one sphere per collision sphere, one cylinder per link (frame origin to the next frame origin)
  var spheres = [];
  for (var k = 0; k < D.sphere_radius.length; ++k) {
    var m = new THREE.Mesh(new THREE.SphereGeometry(D.sphere_radius[k], 16, 12), armMat);
    scene.add(m);
    spheres.push(m);
  }
  var links = [];
  for (var l = 0; l < 9; ++l) {
    var c = new THREE.Mesh(new THREE.CylinderGeometry(0.03, 0.03, 1, 10), linkMat);
    scene.add(c);
    links.push(c);
  }
  var tcpMarker = new THREE.Mesh(new THREE.SphereGeometry(0.02, 12, 8), armMat);
  scene.add(tcpMarker);
  var ball = new THREE.Mesh(new THREE.SphereGeometry(Math.max(D.ball_radius, 0.035), 20, 14), ballMat);
  scene.add(ball);
  var icPoint = new THREE.Mesh(new THREE.SphereGeometry(0.015, 12, 8), icMat);
  scene.add(icPoint);
  var ellipsoid = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16), ellMat);
  ellipsoid.matrixAutoUpdate = false;
  scene.add(ellipsoid);

  function polyline(points, color) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
    var line = new THREE.Line(g, new THREE.LineBasicMaterial({ color: color }));
    scene.add(line);
    return line;
  }
  var ballPath = [], tcpPath = [];
  for (var i = 0; i < n; ++i) {
    if (D.ball_phase[i] >= 2) ballPath.push(D.ball[i][0], D.ball[i][1], D.ball[i][2]);
    tcpPath.push(D.tcp[i][0], D.tcp[i][1], D.tcp[i][2]);
  }
  if (ballPath.length >= 6) polyline(ballPath, 0xff9070);
  polyline(tcpPath, 0x7aa0e0);
  // the plan's predicted hand path: the latest plan at the shown time (D.plans is in time order)
  var maxKnots = 1;
  for (var pi = 0; pi < D.plans.length; ++pi) maxKnots = Math.max(maxKnots, D.plans[pi].p.length / 3);
  var planGeom = new THREE.BufferGeometry();
  var planPos = new THREE.Float32BufferAttribute(new Float32Array(3 * maxKnots), 3);
  planGeom.setAttribute('position', planPos);
  var planLine = new THREE.Line(planGeom, new THREE.LineDashedMaterial({ color: 0x8a2be2, dashSize: 0.02, gapSize: 0.015 }));
  planLine.frustumCulled = false;
  scene.add(planLine);
  var shownPlan = -2;
  function showPlan(t) {
    var k = -1;
    while (k + 1 < D.plans.length && D.plans[k + 1].t <= t) ++k;
    if (k === shownPlan) return;
    shownPlan = k;
    planLine.visible = k >= 0;
    if (k < 0) return;
    var p = D.plans[k].p;
    planPos.array.set(p);
    planPos.needsUpdate = true;
    planGeom.setDrawRange(0, p.length / 3);
    planGeom.computeBoundingSphere();
    planLine.computeLineDistances();
  }

  var up = new THREE.Vector3(0, 1, 0);
  function placeLink(mesh, a, b) {
    var pa = new THREE.Vector3(a[0], a[1], a[2]), pb = new THREE.Vector3(b[0], b[1], b[2]);
    var d = pb.clone().sub(pa), len = d.length();
    mesh.visible = len > 1e-4;
    if (!mesh.visible) return;
    mesh.position.copy(pa).add(pb).multiplyScalar(0.5);
    mesh.scale.set(1, len, 1);
    mesh.quaternion.setFromUnitVectors(up, d.divideScalar(len));
  }

  var idx = 0;
  function show(i) {
    idx = Math.max(0, Math.min(n - 1, i));
    var f = D.frames[idx], s = D.spheres[idx];
    if (f.length === 30) {
      for (var l = 0; l < 9; ++l) placeLink(links[l], f.slice(3 * l, 3 * l + 3), f.slice(3 * l + 3, 3 * l + 6));
      tcpMarker.position.set(f[27], f[28], f[29]);
    }
    if (s.length === 3 * spheres.length)
      for (var k = 0; k < spheres.length; ++k) spheres[k].position.set(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
    showPlan(D.t[idx]);
    var b = D.ball[idx];
    ball.position.set(b[0], b[1], b[2]);
    ball.visible = D.ball_phase[idx] >= 2;  // flying, caught or landed (held: not yet released)
    var ic = D.intercept[idx];
    icPoint.visible = ellipsoid.visible = !!ic;
    if (ic) {
      icPoint.position.set(ic[0], ic[1], ic[2]);
      ellipsoid.matrix.set(ic[4], ic[7], ic[10], ic[0],
                           ic[5], ic[8], ic[11], ic[1],
                           ic[6], ic[9], ic[12], ic[2],
                           0, 0, 0, 1);
    }
    var name = D.state_names[D.state[idx]] || String(D.state[idx]);
    document.getElementById('time').textContent = 't = ' + D.t[idx].toFixed(3) + ' s';
    document.getElementById('state').textContent = name;
    document.getElementById('info').textContent =
        'ball (' + b.map(function (x) { return x.toFixed(3); }).join(', ') + ') m' +
        (ic ? '   intercept (' + ic.slice(0, 3).map(function (x) { return x.toFixed(3); }).join(', ') + ') m at ' +
              ic[3].toFixed(3) + ' s' : '   no intercept yet') +
        '   max KL ' + D.max_kl[idx].toPrecision(3);
    var ev = [];
    for (var e = 0; e < D.events.length && D.events[e].t <= D.t[idx]; ++e)
      ev.push(D.events[e].t.toFixed(3) + '  ' + D.events[e].text);
    document.getElementById('events').textContent = ev.slice(-12).join('\n');
    document.getElementById('slider').value = String(Math.round(1000 * idx / Math.max(1, n - 1)));
  }
  function render() { renderer.render(scene, camera); }
  function indexAt(t) {
    var i = 0;
    while (i + 1 < n && D.t[i + 1] <= t) ++i;
    return i;
  }

  document.getElementById('heading').textContent = D.title;
  var playing = true;
  var hash = /[#&]t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (hash) playing = false;
  var playBtn = document.getElementById('play');
  playBtn.textContent = playing ? 'pause' : 'play';
  playBtn.addEventListener('click', function () {
    playing = !playing;
    if (playing && idx >= n - 1) idx = 0;
    playBtn.textContent = playing ? 'pause' : 'play';
    last = null;
  });
  document.getElementById('slider').addEventListener('input', function (e) {
    show(Math.round(Number(e.target.value) / 1000 * (n - 1)));
    render();
  });
  controls.addEventListener('change', render);
  window.addEventListener('resize', function () {
    W = window.innerWidth; H = window.innerHeight;
    renderer.setSize(W, H);
    camera.aspect = W / H;
    camera.updateProjectionMatrix();
    render();
    reportView();
  });

  // the replay time and the camera of the last render (column-major 4x4 matrices, as three.js keeps them)
  function reportView() {
    camera.updateMatrixWorld();
    report({ t: D.t[idx], index: idx, width: W, height: H,
             projection: camera.projectionMatrix.elements.slice(),
             view: camera.matrixWorldInverse.elements.slice() });
  }
  show(hash ? indexAt(Number(hash[1])) : 0);
  render();
  reportView();
  window.retroView = { camera: camera, show: show, render: render, data: D };

  playTime = D.t[idx];
  function tick(now) {
    if (playing) {
      if (last !== null) playTime += (now - last) / 1000;
      last = now;
      var i = indexAt(playTime);
      if (i !== idx) { show(i); render(); }
      if (idx >= n - 1) { playing = false; playBtn.textContent = 'play'; }
    } else {
      last = null;
      playTime = D.t[idx];
    }
    requestAnimationFrame(tick);
  }
  requestAnimationFrame(tick);
})();
