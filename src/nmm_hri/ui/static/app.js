/* NMM-HRI page: live camera view, tap-to-point, typed or spoken commands, Go ahead / Cancel /
   STOP. The page draws only from the latest state the server sends (msg.view, built in
   nmm_hri/ui/view.py): nothing of an earlier command stays on screen, and a page opened
   later shows the present. Plain JavaScript, no external files. */
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const COLOURS = { red: "#e53935", blue: "#1e88e5", green: "#43a047", yellow: "#fdd835",
    white: "#fafafa", black: "#212121", grey: "#9e9e9e", gray: "#9e9e9e", orange: "#fb8c00",
    purple: "#8e24aa", brown: "#6d4c41", pink: "#ec407a" };
  const MIN_TARGET_PX = 48;  // every object's tap area, in CSS pixels, at the least
  const TAP_MARGIN_PX = 10;  // the tap area reaches this far beyond the drawn outline
  const nmm = window.nmm = { frames: 0, fps: 0, state: "", phase: "", view: null,
    header: null, events: [], connected: false, info: null, stopReports: [], spoken: [],
    synth: [] };

  // ------------------------------------------------------------------ websocket
  let ws = null;
  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(proto + "//" + location.host + "/ws");
    ws.binaryType = "arraybuffer";
    ws.onopen = () => {
      nmm.connected = true;
      if (voiceBox.checked) send({ type: "voice", on: true });  // after a reconnect
      sendRobotSettings();
    };
    ws.onclose = () => {
      nmm.connected = false;
      $("statebadge").textContent = "Not connected";
      $("status").textContent = "The connection to the robot was lost: trying again...";
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") onMessage(JSON.parse(ev.data));
      else onFrame(ev.data);
    };
  }
  function send(obj) {
    if (ws && ws.readyState === WebSocket.OPEN) { ws.send(JSON.stringify(obj)); return true; }
    $("status").textContent = "Not connected to the robot.";
    return false;
  }
  nmm.send = send;

  // ------------------------------------------------------------------ camera frames
  const cam = $("camera");
  const ctx = cam.getContext("2d");
  let drawing = false;
  let pending = null;
  const frameTimes = [];
  function onFrame(buf) {
    const view = new DataView(buf);
    const n = view.getUint32(0, false);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const jpeg = new Blob([new Uint8Array(buf, 4 + n)], { type: "image/jpeg" });
    nmm.frames += 1;
    const now = performance.now();
    frameTimes.push(now);
    while (frameTimes.length && now - frameTimes[0] > 2000) frameTimes.shift();
    nmm.fps = frameTimes.length > 1 ?
      1000 * (frameTimes.length - 1) / (now - frameTimes[0]) : 0;
    pending = { header: header, jpeg: jpeg };
    if (!drawing) drawPending();
  }
  function drawPending() {
    if (!pending) { drawing = false; return; }
    drawing = true;
    const p = pending; pending = null;
    createImageBitmap(p.jpeg).then((bmp) => {
      const ov = p.header.overlay;
      if (cam.width !== ov.w || cam.height !== ov.h) { cam.width = ov.w; cam.height = ov.h; }
      ctx.drawImage(bmp, 0, 0);
      if (bmp.close) bmp.close();
      nmm.header = p.header;
      drawOverlay(p.header);
      if (techOpen()) {
        view3d.draw(p.header.scene3d, p.header);
        $("fps").textContent = nmm.fps.toFixed(1) + " frames/s, t = " + p.header.t.toFixed(1) +
          " s simulated";
      }
      showPointed(ov.pointed);
      drawPending();
    }).catch(() => { drawing = false; });
  }

  function objectInfo(id) {
    return (nmm.info && nmm.info.objects || []).find((x) => x.id === id);
  }
  function nameOf(id) {  // "red cup": never the id on the simple view
    const o = objectInfo(id);
    if (!o) return "an object";
    return o.name || ((o.colour && o.colour !== "none" ? o.colour + " " : "") + o.cls);
  }

  let focusIndex = -1;
  let highlightId = null;  // an object of the list under the pointer or keyboard focus
  function drawOverlay(h) {
    const ov = h.overlay;
    const lw = Math.max(2, ov.w / 240);
    const view = nmm.view || {};
    const cands = (view.question && view.question.choices || []).map((c) => c.id);
    ctx.lineJoin = "round";
    ov.objects.forEach((o, i) => {
      const [x0, y0, x1, y1] = o.box;
      const sel = h.selected.indexOf(o.id) >= 0;
      const cand = cands.indexOf(o.id) >= 0;
      const hi = o.id === highlightId || i === focusIndex;
      // a dark edge under every outline keeps it visible on any background
      ctx.setLineDash([]);
      ctx.strokeStyle = "rgba(0,0,0,0.8)";
      ctx.lineWidth = (o.pointed || sel || cand || hi ? lw * 2.5 : lw) + 2;
      ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
      ctx.setLineDash(cand ? [8, 5] : []);
      ctx.lineWidth = o.pointed || sel || cand || hi ? lw * 2.5 : lw;
      ctx.strokeStyle = o.pointed ? "#ffea00" : (sel ? "#00e5ff" : (cand ? "#ff9100"
        : (hi ? "#ffffff" : (COLOURS[o.colour] || "#ffffff"))));
      ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
    });
    ctx.setLineDash([]);
    // skeleton and pointing ray
    ctx.lineWidth = lw * 1.5;
    ctx.strokeStyle = "#76ff03";
    ov.bones.forEach(([a, b]) => {
      const p = ov.skeleton[a], q = ov.skeleton[b];
      ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
    });
    ctx.fillStyle = "#76ff03";
    Object.keys(ov.skeleton).forEach((k) => {
      const p = ov.skeleton[k];
      ctx.beginPath(); ctx.arc(p[0], p[1], lw * 1.6, 0, 2 * Math.PI); ctx.fill();
    });
    if (ov.ray && ov.pointing) {
      ctx.strokeStyle = "#ff1744"; ctx.lineWidth = lw * 1.5; ctx.setLineDash([10, 6]);
      ctx.beginPath(); ctx.moveTo(ov.ray[0][0], ov.ray[0][1]);
      ctx.lineTo(ov.ray[1][0], ov.ray[1][1]); ctx.stroke(); ctx.setLineDash([]);
    }
  }

  // ------------------------------------------------------------------ tapping the view
  // Each object's tap area is its outline grown by TAP_MARGIN_PX and to at least
  // MIN_TARGET_PX square (CSS pixels). A tap inside one outline chooses it; a tap in the
  // grown areas of two objects asks which, with two big buttons.
  function tapAreas() {
    if (!nmm.header) return [];
    const ov = nmm.header.overlay;
    const r = cam.getBoundingClientRect();
    const k = r.width / ov.w;
    return ov.objects.map((o) => {
      const [x0, y0, x1, y1] = o.box;
      const box = { left: r.left + x0 * k, top: r.top + y0 * k, right: r.left + x1 * k,
        bottom: r.top + y1 * k };
      const cx = (box.left + box.right) / 2, cy = (box.top + box.bottom) / 2;
      const w = Math.max(box.right - box.left + 2 * TAP_MARGIN_PX, MIN_TARGET_PX);
      const h = Math.max(box.bottom - box.top + 2 * TAP_MARGIN_PX, MIN_TARGET_PX);
      return { id: o.id, box: box, area: { left: cx - w / 2, top: cy - h / 2,
        right: cx + w / 2, bottom: cy + h / 2, width: w, height: h } };
    });
  }
  function inside(p, b) { return p[0] >= b.left && p[0] <= b.right && p[1] >= b.top && p[1] <= b.bottom; }
  function distance(p, b) {
    const dx = Math.max(b.left - p[0], 0, p[0] - b.right);
    const dy = Math.max(b.top - p[1], 0, p[1] - b.bottom);
    return Math.hypot(dx, dy);
  }
  function hitTest(x, y) {  // page coordinates (CSS px) -> {kind: one|ask|none, ids}
    const p = [x, y];
    const areas = tapAreas();
    const inBox = areas.filter((a) => inside(p, a.box));
    if (inBox.length) {  // the smallest outline under the finger
      inBox.sort((a, b) => (a.box.right - a.box.left) * (a.box.bottom - a.box.top) -
        (b.box.right - b.box.left) * (b.box.bottom - b.box.top));
      return { kind: "one", ids: [inBox[0].id] };
    }
    const near = areas.filter((a) => inside(p, a.area));
    if (near.length === 1) return { kind: "one", ids: [near[0].id] };
    if (near.length > 1) {
      near.sort((a, b) => distance(p, a.box) - distance(p, b.box));
      return { kind: "ask", ids: [near[0].id, near[1].id] };
    }
    return { kind: "none", ids: [] };
  }
  nmm.tapAreas = tapAreas; nmm.hitTest = hitTest;
  cam.addEventListener("click", (ev) => {
    const hit = hitTest(ev.clientX, ev.clientY);
    if (hit.kind === "one") send({ type: "tap", object: hit.ids[0] });
    else if (hit.kind === "ask") askBetween(hit.ids);
    else showNotice("There is no object there. Tap on an object, or choose it from the list.");
  });
  function askBetween(ids) {
    const box = $("betweenbtns");
    box.textContent = "";
    ids.forEach((id) => box.appendChild(objectButton(id, () => {
      $("between").hidden = true; send({ type: "tap", object: id });
    })));
    const no = document.createElement("button");
    no.type = "button"; no.textContent = "Neither";
    no.addEventListener("click", () => { $("between").hidden = true; });
    box.appendChild(no);
    $("between").hidden = false;
    box.firstChild.focus();
  }
  function objectButton(id, onClick) {
    const b = document.createElement("button");
    b.type = "button";
    const o = objectInfo(id);
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = COLOURS[o && o.colour] || "#ffffff";
    sw.setAttribute("aria-hidden", "true");
    b.appendChild(sw);
    const t = document.createElement("span");
    t.textContent = nameOf(id);
    b.appendChild(t);
    b.addEventListener("click", onClick);
    return b;
  }
  cam.addEventListener("keydown", (ev) => {
    const objs = nmm.header ? nmm.header.overlay.objects : [];
    if (!objs.length) return;
    if (ev.key === "ArrowRight" || ev.key === "ArrowDown") {
      focusIndex = (focusIndex + 1) % objs.length; ev.preventDefault();
    } else if (ev.key === "ArrowLeft" || ev.key === "ArrowUp") {
      focusIndex = (focusIndex - 1 + objs.length) % objs.length; ev.preventDefault();
    } else if ((ev.key === "Enter" || ev.key === " ") && focusIndex >= 0) {
      send({ type: "tap", object: objs[focusIndex].id }); ev.preventDefault();
    } else return;
    $("focusname").textContent = focusIndex >= 0 ? "Chosen: " + nameOf(objs[focusIndex].id) : "";
  });

  // the objects beside the view: a colour swatch and a name each, never over the image
  function fillObjects() {
    const ul = $("objects");
    ul.textContent = "";
    (nmm.info && nmm.info.objects || []).forEach((o) => {
      const li = document.createElement("li");
      const b = objectButton(o.id, () => send({ type: "tap", object: o.id }));
      b.dataset.id = o.id;
      b.addEventListener("pointerenter", () => { highlightId = o.id; });
      b.addEventListener("pointerleave", () => { highlightId = null; });
      b.addEventListener("focus", () => { highlightId = o.id; });
      b.addEventListener("blur", () => { highlightId = null; });
      li.appendChild(b);
      ul.appendChild(li);
    });
    markObjects();
  }
  let pointedNow = null;
  function showPointed(id) {
    if (id === pointedNow) return;
    pointedNow = id || null;
    $("pointed").textContent = id ? "the " + nameOf(id) : "nothing";
    markObjects();
  }
  function markObjects() {
    const view = nmm.view || {};
    const cands = (view.question && view.question.choices || []).map((c) => c.id);
    const selected = nmm.header ? nmm.header.selected : [];
    document.querySelectorAll("#objects button").forEach((b) => {
      const id = b.dataset.id;
      b.classList.toggle("pointed", id === pointedNow);
      b.classList.toggle("selected", selected.indexOf(id) >= 0);
      b.classList.toggle("candidate", cands.indexOf(id) >= 0);
      b.setAttribute("aria-pressed", selected.indexOf(id) >= 0 ? "true" : "false");
    });
  }

  // ------------------------------------------------------------------ 3D view
  const view3d = new window.View3D($("view3d"));
  $("rotl").addEventListener("click", () => view3d.turn(-0.3, 0));
  $("rotr").addEventListener("click", () => view3d.turn(0.3, 0));
  $("zoomin").addEventListener("click", () => view3d.zoom(0.85));
  $("zoomout").addEventListener("click", () => view3d.zoom(1.18));

  // ------------------------------------------------------------------ controls
  function stopNow(source) {
    send({ type: "stop", source: source });
    showNotice("STOP sent.");
  }
  $("stop").addEventListener("click", () => stopNow("button"));
  document.addEventListener("keydown", (ev) => { if (ev.key === "Escape") stopNow("key"); });
  $("textform").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const text = $("text").value.trim();
    if (!text) return;
    if (send({ type: "text", text: text })) $("text").value = "";
  });
  $("confirm").addEventListener("click", () => send({ type: "confirm" }));
  $("cancel").addEventListener("click", () => send({ type: "cancel" }));
  $("act").addEventListener("click", () => {
    const name = $("example").value;
    if (name) send({ type: "act", name: name });
  });
  function techOpen() { return !$("tech").hidden; }
  $("techtoggle").addEventListener("click", () => {
    const open = !techOpen();
    $("tech").hidden = !open;
    $("techtoggle").setAttribute("aria-expanded", open ? "true" : "false");
    $("techtoggle").querySelector(".wide").textContent = open ? "Simple view" : "Technical view";
    $("techtoggle").querySelector(".narrow").textContent = open ? "Simple" : "Details";
    if (open) $("tech").scrollIntoView({ block: "start" });
    else window.scrollTo(0, 0);
  });

  // ------------------------------------------------------------------ microphone
  // The microphone is open while the talk button is held, and all the time when "Listen
  // all the time" is on: every chunk goes to the server, whose keyword spotter halts the
  // arm on "stop" / "freeze" / "halt" at once, and whose listener (when speech is
  // installed) takes each utterance said without the button as a command. The meter shows
  // the level of each ~100 ms chunk.
  const mic = { stream: null, ctx: null, node: null, src: null, sink: null, on: false,
    open: false, opening: null, available: false };
  nmm.level = 0; nmm.levelMax = 0;
  function showLevel(pcm) {
    let sum = 0;
    for (let i = 0; i < pcm.length; i++) sum += pcm[i] * pcm[i];
    const rms = Math.sqrt(sum / Math.max(1, pcm.length)) / 32768;
    nmm.level = Math.min(1, rms * 4);
    nmm.levelMax = Math.max(nmm.levelMax, nmm.level);
    $("level").value = nmm.level;
  }
  async function openMic() {
    if (mic.open) return true;
    if (mic.opening) return mic.opening;
    if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
      $("micstatus").textContent = "This browser gives no microphone here (it needs https or localhost).";
      return false;
    }
    mic.opening = (async () => {
      try {
        // no automatic gain: it over-amplified and clipped the first word of a command
        // (the recogniser copes with level); echo cancellation keeps the robot's voice out
        mic.stream = await navigator.mediaDevices.getUserMedia({ audio: { channelCount: 1,
          echoCancellation: true, noiseSuppression: false, autoGainControl: false } });
        mic.ctx = new (window.AudioContext || window.webkitAudioContext)();
        await mic.ctx.audioWorklet.addModule("/static/mic-worklet.js");
        mic.src = mic.ctx.createMediaStreamSource(mic.stream);
        mic.node = new AudioWorkletNode(mic.ctx, "pcm16-capture",
          { processorOptions: { targetRate: 16000 } });
        mic.node.port.onmessage = (e) => {
          showLevel(new Int16Array(e.data));
          if (ws && ws.readyState === WebSocket.OPEN) { ws.send(e.data); nmm.audioChunks = (nmm.audioChunks || 0) + 1; }
        };
        mic.src.connect(mic.node);
        // Firefox renders only what reaches the output: a silent path keeps the node pulled
        mic.sink = mic.ctx.createGain();
        mic.sink.gain.value = 0;
        mic.node.connect(mic.sink).connect(mic.ctx.destination);
        if (mic.ctx.state !== "running") {  // it never runs without a sound device
          await Promise.race([mic.ctx.resume(), new Promise((ok) => setTimeout(ok, 2000))]);
          if (mic.ctx.state !== "running")
            throw new Error("the browser's audio does not start (is there a sound device?)");
        }
        mic.open = true;
        return true;
      } catch (err) {
        $("micstatus").textContent = "The microphone does not work here: " + err.message;
        closeMic();
        return false;
      } finally {
        mic.opening = null;
      }
    })();
    return mic.opening;
  }
  function closeMic() {
    if (mic.src) mic.src.disconnect();
    if (mic.node) mic.node.disconnect();
    if (mic.sink) mic.sink.disconnect();
    if (mic.stream) mic.stream.getTracks().forEach((t) => t.stop());
    if (mic.ctx) mic.ctx.close();
    mic.stream = mic.ctx = mic.node = mic.src = mic.sink = null;
    mic.open = false;
    $("level").value = 0;
  }
  async function micStart() {
    if (mic.on || !mic.available) return;
    if (!(await openMic())) { micReleased(); return; }
    mic.on = true;
    send({ type: "mic_start" });
    $("mic").setAttribute("aria-pressed", "true");
    $("mic").textContent = "Listening: let go to send";
  }
  function micReleased() {
    mic.on = false;
    $("mic").setAttribute("aria-pressed", "false");
    $("mic").textContent = "Hold to talk";
    if (!$("always").checked) closeMic();
  }
  function micStop() {
    if (!mic.on) return;
    micReleased();
    send({ type: "mic_stop" });
    $("micstatus").textContent = "Recognising...";
  }
  $("always").addEventListener("change", async () => {
    send({ type: "listen", on: $("always").checked });
    if ($("always").checked) {
      if (await openMic()) $("micstatus").textContent = nmm.listens
        ? "Listening: just speak, no button needed. Say “stop” at any time."
        : "Listening for “stop”.";
      else $("always").checked = false;
    } else {
      if (!mic.on) closeMic();
      $("micstatus").textContent = "";
    }
  });
  // the robot's own words must not come back in as a command
  let speaking = 0;
  function robotSpeaking(on) {
    speaking = Math.max(0, speaking + (on ? 1 : -1));
    send({ type: "robot_speaking", on: speaking > 0 });
  }
  function robotStartsSpeaking(maxMs) {  // -> end(): once, also if no "ended" ever comes
    let ended = false;
    const end = () => { if (!ended) { ended = true; robotSpeaking(false); } };
    robotSpeaking(true);
    setTimeout(end, maxMs);
    return end;
  }
  nmm.micStart = micStart; nmm.micStop = micStop;
  const micBtn = $("mic");
  micBtn.addEventListener("pointerdown", (ev) => {
    ev.preventDefault();
    // held, the button keeps the pointer even when the page below it changes
    if (micBtn.setPointerCapture) micBtn.setPointerCapture(ev.pointerId);
    micStart();
  });
  micBtn.addEventListener("pointerup", () => micStop());
  micBtn.addEventListener("pointerleave", () => { if (mic.on) micStop(); });
  micBtn.addEventListener("keydown", (ev) => {
    if ((ev.key === " " || ev.key === "Enter") && !ev.repeat) {
      ev.preventDefault();
      if (mic.on) micStop(); else micStart();
    }
  });

  // ------------------------------------------------------------------ the robot's voice
  // "Read questions aloud" (on by default): the browser's own speech synthesis says each
  // question and each "Shall I go ahead?". "Robot's own voice": the server's offline voice
  // (Piper or espeak-ng) instead; the page fetches each WAV and plays it.
  const speakBox = $("speak");
  const voiceBox = $("voice");
  const voice = { ctx: null, playing: Promise.resolve() };
  voiceBox.addEventListener("change", () => {
    if (voiceBox.checked && !voice.ctx) {
      const AC = window.AudioContext || window.webkitAudioContext;
      if (AC) voice.ctx = new AC();
    }
    if (voice.ctx && voiceBox.checked) voice.ctx.resume().catch(() => {});
    send({ type: "voice", on: voiceBox.checked });
    $("voicestatus").textContent = voiceBox.checked ? "The robot will speak with its own voice." : "";
  });
  function showVoice(v) {
    if (!v) return;
    voiceBox.disabled = !v.available;
  }
  // ------------------------------------------------------------------ carer settings
  // per person, on this device (localStorage): read aloud, speaking speed, text size
  const SETTINGS_KEY = "nmm-hri.settings";
  const DEFAULTS = { speak: true, rate: 1, text: 112.5, confirm: "", arm: "" };
  function loadAll() {
    try {
      const all = JSON.parse(localStorage.getItem(SETTINGS_KEY) || "{}");
      return { current: all.current || "", users: all.users || {} };
    } catch (err) { return { current: "", users: {} }; }
  }
  function settingsOf(name) {
    return Object.assign({}, DEFAULTS, loadAll().users[name] || {});
  }
  const settings = Object.assign({}, DEFAULTS);
  nmm.settings = settings;
  function applySettings(s) {
    Object.assign(settings, s);
    speakBox.checked = !!s.speak;
    document.documentElement.style.fontSize = s.text === DEFAULTS.text ? "" : s.text + "%";
    sendRobotSettings();
  }
  function sendRobotSettings() {  // the robot asks before every motion, or only risky ones;
    // and which hand the person points with (the robot's settings, not only this page's)
    if (!ws || ws.readyState !== WebSocket.OPEN) return;
    if (settings.confirm) send({ type: "confirm_mode", mode: settings.confirm });
    if (settings.arm) send({ type: "pointing_arm", arm: settings.arm });
  }
  function fillSettingsForm(name) {
    const s = settingsOf(name);
    $("setuser").value = name;
    $("setspeak").checked = !!s.speak;
    $("setrate").value = String(s.rate);
    $("settext").value = String(s.text);
    $("setconfirm").value = s.confirm || "";
    $("setarm").value = s.arm || "";
    const list = $("setusers");
    list.textContent = "";
    Object.keys(loadAll().users).forEach((u) => {
      const o = document.createElement("option"); o.value = u; list.appendChild(o);
    });
  }
  function showSettings(open) {
    $("settings").hidden = !open;
    $("settingsbtn").setAttribute("aria-expanded", open ? "true" : "false");
    if (open) { fillSettingsForm(loadAll().current); $("settings").scrollIntoView(); $("setuser").focus(); }
  }
  $("settingsbtn").addEventListener("click", () => showSettings($("settings").hidden));
  $("setclose").addEventListener("click", () => showSettings(false));
  $("setuser").addEventListener("change", () => {  // another person: their saved settings
    const name = $("setuser").value.trim();
    const s = settingsOf(name);
    $("setspeak").checked = !!s.speak; $("setrate").value = String(s.rate);
    $("settext").value = String(s.text);
    $("setconfirm").value = s.confirm || "";
    $("setarm").value = s.arm || "";
  });
  $("setsave").addEventListener("click", () => {
    const name = $("setuser").value.trim();
    const s = { speak: $("setspeak").checked, rate: parseFloat($("setrate").value),
      text: parseFloat($("settext").value), confirm: $("setconfirm").value,
      arm: $("setarm").value };
    const all = loadAll();
    all.users[name] = s; all.current = name;
    try {
      localStorage.setItem(SETTINGS_KEY, JSON.stringify(all));
      $("setstatus").textContent = "Saved" + (name ? " for " + name : "") + ".";
    } catch (err) {
      $("setstatus").textContent = "This browser does not keep settings: " + err.message;
    }
    applySettings(s);
  });
  speakBox.addEventListener("change", () => { settings.speak = speakBox.checked; });
  applySettings(settingsOf(loadAll().current));

  let lastSpoken = "";
  function speakAloud(text) {
    if (!speakBox.checked || voiceBox.checked || !text || text === lastSpoken) return;
    lastSpoken = text;
    const rec = { text: text, engine: "speechSynthesis", error: null };
    try {
      if (!window.speechSynthesis || !window.SpeechSynthesisUtterance)
        throw new Error("this browser cannot speak");
      window.speechSynthesis.cancel();
      const u = new window.SpeechSynthesisUtterance(text);
      u.lang = "en";
      let end = () => {};
      u.onstart = () => { end = robotStartsSpeaking(20000); };
      u.onend = u.onerror = () => end();
      u.rate = settings.rate || 1;
      rec.rate = u.rate;
      window.speechSynthesis.speak(u);
    } catch (err) {
      rec.error = String(err && err.message || err);
    }
    nmm.synth.push(rec);
  }
  async function playSpeech(p) {
    const rec = { id: p.id, text: p.text, bytes: 0, duration: 0, rate: 0, played: false };
    try {
      const r = await fetch(p.url);
      if (!r.ok) throw new Error("HTTP " + r.status);
      const data = await r.arrayBuffer();
      rec.bytes = data.byteLength;
      const buf = await voice.ctx.decodeAudioData(data);
      rec.duration = buf.duration; rec.rate = buf.sampleRate;
      // one sentence after the other, never on top of each other
      voice.playing = voice.playing.then(() => new Promise((done) => {
        const src = voice.ctx.createBufferSource();
        src.buffer = buf;
        src.connect(voice.ctx.destination);
        const end = robotStartsSpeaking(1000 * buf.duration + 500);
        src.onended = () => { rec.played = true; end(); done(); };
        src.start();
        setTimeout(done, 1000 * buf.duration + 500);  // a suspended output must not block
      }));
    } catch (err) {
      rec.error = String(err && err.message || err);
      $("voicestatus").textContent = "Could not play the robot's voice: " + rec.error;
    }
    nmm.spoken.push(rec);
  }

  // ------------------------------------------------------------------ messages
  function onMessage(msg) {
    if (msg.type === "hello") {
      nmm.info = msg.info;
      fillObjects();
      fillExamples(msg.examples || []);
      showSpeech(msg.speech);
      showVoice(msg.voice);
      showStopWords(msg.stop_words, msg.listener);
      showStages(msg.info);
      showError(msg.error);
      return;
    }
    if (msg.type === "state") { onState(msg); return; }
    if (msg.type === "event") {
      nmm.events.push(msg);
      if (nmm.events.length > 500) nmm.events.shift();
      onEvent(msg.kind, msg.payload || {}, msg.t, msg.replay);
    }
  }

  function showError(text) { const e = $("error"); e.hidden = !text; e.textContent = text || ""; }
  function showStages(info) {
    if (!info || !info.stages) return;
    const s = info.stages;
    $("stages").textContent = "Scene: " + s.scene + " · pointing: " + s.pointing +
      " · speech: " + s.speech + " · planner: " + s.planner + " · time x" + info.time_scale;
  }
  function showSpeech(sp) {
    if (!sp) return;
    mic.available = !!sp.available;
    $("speech").textContent = sp.available ? "Speech recognition: " + sp.name
      : "Speech recognition is not installed (" + sp.reason + ").";
    if (!sp.available) {
      $("micstatus").textContent = "Speech recognition is not installed: type instead.";
      micBtn.disabled = true;
      micBtn.hidden = true;
    } else {
      micBtn.disabled = false;
      micBtn.hidden = false;
    }
  }
  function showStopWords(sw, listener) {
    if (!sw) return;
    nmm.listens = !!(listener && listener.available);
    $("alwaysrow").hidden = !sw.available && !nmm.listens;
    $("alwayslabel").textContent = nmm.listens ? "Listen all the time (no button)"
      : "Listen for “stop” all the time";
  }
  function fillExamples(list) {
    const sel = $("example");
    sel.textContent = "";
    list.forEach((e) => {
      const o = document.createElement("option");
      o.value = e.name; o.textContent = e.name.replace(/_/g, " ") + ": \u201C" + e.said + "\u201D";
      sel.appendChild(o);
    });
  }

  // ------------------------------------------------------------------ the present
  let viewAt = { at: 0, now: 0, received: 0 };
  function when() {  // how long ago this phase began, in words
    if (!nmm.view) return "";
    const age = viewAt.now - viewAt.at + (performance.now() - viewAt.received) / 1000;
    if (age < 20) return "just now";
    if (age < 60) return "less than a minute ago";
    const min = Math.round(age / 60);
    if (min < 60) return min === 1 ? "a minute ago" : min + " minutes ago";
    return "more than an hour ago";
  }
  function showWhen() {
    const v = nmm.view;
    $("when").textContent = v && v.phase !== "idle" ? " (" + when() + ")" : "";
  }
  setInterval(showWhen, 5000);

  function showNotice(text) {
    const n = $("notice");
    n.hidden = !text; n.textContent = text || "";
  }

  function onState(msg) {
    nmm.state = msg.state;
    if (msg.info && msg.info.objects) {
      const had = nmm.info && nmm.info.objects && nmm.info.objects.length;
      nmm.info = msg.info; showStages(msg.info);
      if (!had) fillObjects();
    }
    showSpeech(msg.speech);
    showError(msg.error);
    if (msg.view) render(msg.view);
    if (msg.state !== "listening" && $("micstatus").textContent === "Recognising...")
      $("micstatus").textContent = "";
  }

  function render(v) {
    const before = nmm.view;
    nmm.view = v; nmm.phase = v.phase;
    viewAt = { at: v.at, now: v.now, received: performance.now() };
    const badge = $("statebadge");
    badge.textContent = v.title;
    badge.className = "badge phase-" + v.phase;
    $("status").textContent = v.headline;
    showNotice(v.notice);
    showWhen();
    $("between").hidden = true;
    // what was heard and understood (this command only)
    const up = $("understoodpanel");
    $("heard").textContent = v.heard ? "You said: \u201C" + v.heard + "\u201D" : "";
    $("heard").hidden = !v.heard;
    $("program").textContent = v.understood;
    $("program").hidden = !v.understood;
    $("selected").textContent = v.selected.length ? "You chose " +
      v.selected.join(", then ") + "." : "";
    $("selected").hidden = !v.selected.length || v.understood !== "";
    up.hidden = !(v.heard || v.understood || v.selected.length);
    // the question
    const qp = $("questionpanel");
    if (v.question) {
      qp.hidden = false;
      $("question").textContent = v.question.text;
      $("questionhow").textContent = v.question.how;
      const box = $("candidates");
      box.textContent = "";
      v.question.choices.forEach((c) => {
        const b = objectButton(c.id, () => send({ type: "tap", object: c.id }));
        b.classList.add("cand");
        box.appendChild(b);
      });
      const no = document.createElement("button");
      no.type = "button"; no.className = "cancel"; no.textContent = "Cancel";
      no.addEventListener("click", () => send({ type: "cancel" }));
      box.appendChild(no);
    } else {
      qp.hidden = true;
      $("candidates").textContent = "";
    }
    // go ahead / cancel
    $("confirmrow").hidden = ["confirm", "listening", "heard"].indexOf(v.phase) < 0;
    $("confirm").hidden = v.phase !== "confirm";
    // the steps
    const pp = $("progresspanel");
    const steps = v.steps || [];
    pp.hidden = !steps.length || v.phase === "confirm";  // the sentence says it before
    const list = $("progress");
    list.textContent = "";
    const MARK = { done: "\u2714 ", running: "\u25B6 ", failed: "\u2716 ", "not done": "\u2013 ",
      pending: "" };
    steps.forEach((s) => {
      const li = document.createElement("li");
      li.className = s.status === "not done" ? "notdone" : s.status;
      const m = document.createElement("span");
      m.className = "mark"; m.setAttribute("aria-hidden", "true");
      m.textContent = MARK[s.status] || "";
      li.appendChild(m);
      li.appendChild(document.createTextNode(s.text + (s.status === "running" ? " (now)" : "")));
      list.appendChild(li);
    });
    const doneN = steps.filter((s) => s.status === "done").length;
    let stepnow = "";
    $("stepnow").textContent = stepnow;
    $("stepnow").hidden = !stepnow;
    let outcome = "";
    if (v.phase === "done") outcome = "Done: " + (v.of === 1 ? "the step is" : "all " + v.of +
      " steps are") + " finished.";
    else if (v.phase === "stopped") outcome = "Stopped after " + doneN + " of " + v.of + " steps.";
    else if (v.phase === "failed") outcome = "Not finished: " + doneN + " of " + v.of +
      " steps done.";
    $("outcome").textContent = outcome;
    $("outcome").hidden = !outcome;
    markObjects();
    renderTech(v.tech || {});
    if (v.phase === "confirm" && (!before || before.phase !== "confirm")) $("confirm").focus();
    if (v.phase === "question") speakAloud(v.question ? v.question.text : v.headline);
    else if (v.phase === "confirm") speakAloud(v.understood + " Shall I go ahead?");
  }
  nmm.render = render;

  function fillList(id, items) {
    const ol = $(id);
    ol.textContent = "";
    (items || []).forEach((t) => { const li = document.createElement("li"); li.textContent = t; ol.appendChild(li); });
  }
  function renderTech(t) {
    $("transcript").textContent = (t.transcript || []).join("  ");
    fillList("sequence", t.sequence);
    fillList("techprogram", t.program);
    $("verdict").textContent = t.verdict ? "verdict: " + t.verdict + (t.reason ? " (" + t.reason + ")" : "") +
      (t.planner ? " · planner: " + t.planner : "") + (t.result ? " · result: " + t.result : "") : "";
    fillList("timings", (t.timings || []).concat(t.checks || []));
  }

  function onEvent(kind, p, t, replay) {
    const log = $("log");
    const e = document.createElement("li");
    e.textContent = (t !== undefined ? t.toFixed(2) + "  " : "") + kind + "  " +
      JSON.stringify(p).slice(0, 160);
    log.insertBefore(e, log.firstChild);
    while (log.childNodes.length > 200) log.removeChild(log.lastChild);
    if (replay) return;  // the technical log only: the page shows the present (the state)
    if (kind === "stop_report") nmm.stopReports.push(p);
    else if (kind === "robot_says") $("robotsays").textContent = p.text;
    else if (kind === "speech_audio" && voiceBox.checked && voice.ctx) playSpeech(p);
  }

  connect();
})();
