/* NMM-HRI page: live camera with overlay, tap-to-point, text/microphone commands,
   confirm / cancel / STOP. Plain JavaScript, no external files. */
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const COLOURS = { red: "#e53935", blue: "#1e88e5", green: "#43a047", yellow: "#fdd835",
    white: "#fafafa", black: "#212121", grey: "#9e9e9e", gray: "#9e9e9e", orange: "#fb8c00",
    purple: "#8e24aa", brown: "#6d4c41", pink: "#ec407a" };
  const nmm = window.nmm = { frames: 0, fps: 0, state: "", header: null, events: [],
    connected: false, info: null, stopReports: [], spoken: [] };

  // ------------------------------------------------------------------ websocket
  let ws = null;
  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(proto + "//" + location.host + "/ws");
    ws.binaryType = "arraybuffer";
    ws.onopen = () => {
      nmm.connected = true; setStatus("Connected.");
      if (voiceBox.checked) send({ type: "voice", on: true });  // after a reconnect
    };
    ws.onclose = () => {
      nmm.connected = false;
      setStatus("Connection lost: reconnecting...");
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") onMessage(JSON.parse(ev.data));
      else onFrame(ev.data);
    };
  }
  function send(obj) {
    if (ws && ws.readyState === WebSocket.OPEN) { ws.send(JSON.stringify(obj)); return true; }
    setStatus("Not connected to the robot.");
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
      view3d.draw(p.header.scene3d, p.header);
      $("fps").textContent = "(" + nmm.fps.toFixed(0) + " frames/s, t = " +
        p.header.t.toFixed(1) + " s)";
      $("pointed").textContent = ov.pointed ? nameOf(ov.pointed) : "nothing";
      drawPending();
    }).catch(() => { drawing = false; });
  }

  function nameOf(id) {
    const o = (nmm.info && nmm.info.objects || []).find((x) => x.id === id);
    if (!o) return id;
    return (o.colour && o.colour !== "none" ? o.colour + " " : "") + o.cls + " (" + id + ")";
  }

  let focusIndex = -1;
  function drawOverlay(h) {
    const ov = h.overlay;
    const lw = Math.max(2, ov.w / 240);
    ctx.lineJoin = "round";
    ctx.font = "bold " + Math.round(ov.w / 42) + "px system-ui, sans-serif";
    ov.objects.forEach((o, i) => {
      const [x0, y0, x1, y1] = o.box;
      const sel = h.selected.indexOf(o.id);
      const cand = h.candidates.indexOf(o.id) >= 0;
      ctx.setLineDash(cand ? [8, 5] : []);
      ctx.lineWidth = o.pointed ? lw * 2.5 : (sel >= 0 || cand ? lw * 2 : lw);
      ctx.strokeStyle = o.pointed ? "#ffea00" : (sel >= 0 ? "#00e5ff" : (cand ? "#ff9100"
        : (COLOURS[o.colour] || "#ffffff")));
      ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
      if (i === focusIndex) {
        ctx.setLineDash([]); ctx.lineWidth = lw * 1.5; ctx.strokeStyle = "#ff9800";
        ctx.strokeRect(x0 - 4, y0 - 4, x1 - x0 + 8, y1 - y0 + 8);
      }
      ctx.setLineDash([]);
      let label = o.id;
      if (sel >= 0) label = (sel + 1) + ": " + label;
      if (o.pointed) label = "\u261B " + label;
      const tw = ctx.measureText(label).width + 6;
      const th = ov.w / 34;
      const ly = Math.max(th, y0 - 2);
      ctx.fillStyle = "rgba(0,0,0,0.65)";
      ctx.fillRect(x0, ly - th, tw, th);
      ctx.fillStyle = o.pointed ? "#ffea00" : "#ffffff";
      ctx.fillText(label, x0 + 3, ly - th * 0.22);
    });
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

  function canvasPoint(ev) {
    const r = cam.getBoundingClientRect();
    return [(ev.clientX - r.left) * cam.width / r.width, (ev.clientY - r.top) * cam.height / r.height];
  }
  cam.addEventListener("click", (ev) => {
    const [u, v] = canvasPoint(ev);
    send({ type: "tap", u: u, v: v });
  });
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

  // ------------------------------------------------------------------ 3D view
  const view3d = new window.View3D($("view3d"));
  $("rotl").addEventListener("click", () => view3d.turn(-0.3, 0));
  $("rotr").addEventListener("click", () => view3d.turn(0.3, 0));
  $("zoomin").addEventListener("click", () => view3d.zoom(0.85));
  $("zoomout").addEventListener("click", () => view3d.zoom(1.18));

  // ------------------------------------------------------------------ controls
  $("stop").addEventListener("click", () => { send({ type: "stop", source: "button" });
    setStatus("STOP sent."); });
  document.addEventListener("keydown", (ev) => {
    if (ev.key === "Escape") { send({ type: "stop", source: "key" }); setStatus("STOP sent."); }
  });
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

  // ------------------------------------------------------------------ microphone
  const mic = { stream: null, ctx: null, node: null, src: null, sink: null, on: false,
    available: false };
  async function micStart() {
    if (mic.on) return;
    if (!mic.available) { setStatus($("micstatus").textContent); return; }
    if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
      $("micstatus").textContent = "This browser gives no microphone here (it needs https or localhost).";
      return;
    }
    try {
      // no automatic gain: it over-amplified and clipped the first word of a command
      // (the recogniser copes with level); echo cancellation keeps the robot's own voice out
      mic.stream = await navigator.mediaDevices.getUserMedia({ audio: { channelCount: 1,
        echoCancellation: true, noiseSuppression: false, autoGainControl: false } });
      mic.ctx = new (window.AudioContext || window.webkitAudioContext)();
      await mic.ctx.audioWorklet.addModule("/static/mic-worklet.js");
      mic.src = mic.ctx.createMediaStreamSource(mic.stream);
      mic.node = new AudioWorkletNode(mic.ctx, "pcm16-capture",
        { processorOptions: { targetRate: 16000 } });
      mic.node.port.onmessage = (e) => {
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
      mic.on = true;
      send({ type: "mic_start" });
      $("mic").setAttribute("aria-pressed", "true");
      $("mic").textContent = "Listening... release to send";
    } catch (err) {
      $("micstatus").textContent = "Microphone unavailable: " + err.message;
      micCleanup();
    }
  }
  function micCleanup() {
    if (mic.src) mic.src.disconnect();
    if (mic.node) mic.node.disconnect();
    if (mic.sink) mic.sink.disconnect();
    if (mic.stream) mic.stream.getTracks().forEach((t) => t.stop());
    if (mic.ctx) mic.ctx.close();
    mic.stream = mic.ctx = mic.node = mic.src = mic.sink = null;
    mic.on = false;
    $("mic").setAttribute("aria-pressed", "false");
    $("mic").textContent = "Hold to talk";
  }
  function micStop() {
    if (!mic.on) return;
    micCleanup();
    send({ type: "mic_stop" });
    $("micstatus").textContent = "Recognising...";
  }
  nmm.micStart = micStart; nmm.micStop = micStop;
  const micBtn = $("mic");
  micBtn.addEventListener("pointerdown", (ev) => { ev.preventDefault(); micStart(); });
  micBtn.addEventListener("pointerup", () => micStop());
  micBtn.addEventListener("pointerleave", () => { if (mic.on) micStop(); });
  micBtn.addEventListener("keydown", (ev) => {
    if ((ev.key === " " || ev.key === "Enter") && !ev.repeat) {
      ev.preventDefault();
      if (mic.on) micStop(); else micStart();
    }
  });

  // ------------------------------------------------------------------ the robot's voice
  // Opt-in: the server speaks only while a page has this on; the page fetches each WAV,
  // decodes it and plays it (the click on the toggle lets the page play sound).
  const voiceBox = $("voice");
  const voice = { ctx: null, playing: Promise.resolve() };
  voiceBox.addEventListener("change", () => {
    if (voiceBox.checked && !voice.ctx) {
      const AC = window.AudioContext || window.webkitAudioContext;
      if (AC) voice.ctx = new AC();
    }
    if (voice.ctx && voiceBox.checked) voice.ctx.resume().catch(() => {});
    send({ type: "voice", on: voiceBox.checked });
    $("voicestatus").textContent = voiceBox.checked ? "The robot will speak." : "";
  });
  function showVoice(v) {
    if (!v) return;
    voiceBox.disabled = !v.available;
    if (!v.available) $("voicestatus").textContent = "No offline voice: " + v.reason;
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
        src.onended = () => { rec.played = true; done(); };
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
  function setStatus(text) { $("status").textContent = text; }
  function onMessage(msg) {
    if (msg.type === "hello") {
      nmm.info = msg.info;
      fillExamples(msg.examples || []);
      showSpeech(msg.speech);
      showVoice(msg.voice);
      showStages(msg.info);
      if (msg.error) showError(msg.error);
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
      : "Speech recognition is not installed (" + sp.reason + "). Type your command instead.";
    if (!sp.available) {
      $("micstatus").textContent = "Speech recognition is not installed: type your command.";
      micBtn.disabled = true;
    } else {
      micBtn.disabled = false;
      if (!$("micstatus").textContent.startsWith("Recognising")) $("micstatus").textContent = "";
    }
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

  function onState(msg) {
    nmm.state = msg.state;
    if (msg.info) { nmm.info = msg.info; showStages(msg.info); }
    showSpeech(msg.speech);
    showError(msg.error);
    const badge = $("statebadge");
    badge.textContent = msg.state;
    badge.className = "badge " + msg.state;
    if (msg.message) setStatus(msg.message);
    if (msg.state !== "listening" && $("micstatus").textContent === "Recognising...")
      $("micstatus").textContent = "";
    $("confirm").disabled = msg.state !== "confirm";
    $("cancel").disabled = ["confirm", "clarify", "listening"].indexOf(msg.state) < 0;
    $("act").disabled = ["running", "acting", "confirm"].indexOf(msg.state) >= 0;
    $("selected").textContent = msg.selected && msg.selected.length ?
      msg.selected.map((x, i) => (i + 1) + ". " + x).join(", ") : "none";
    const qp = $("questionpanel");
    if (msg.state === "clarify" && msg.question) {
      qp.hidden = false;
      $("question").textContent = msg.question.text;
      const box = $("candidates");
      box.textContent = "";
      msg.question.candidates.forEach((c) => {
        const b = document.createElement("button");
        b.type = "button"; b.className = "cand"; b.textContent = c.name + " (" + c.id + ")";
        b.addEventListener("click", () => send({ type: "tap", object: c.id }));
        box.appendChild(b);
      });
    } else {
      qp.hidden = true;
    }
    if (msg.state === "confirm") $("confirm").focus();
  }

  function li(text, cls) {
    const e = document.createElement("li");
    e.textContent = text;
    if (cls) e.className = cls;
    return e;
  }
  let liveWords = [];
  function renderTranscript(words) {
    const p = $("transcript");
    p.textContent = "";
    const tl = $("timeline");
    tl.textContent = "";
    if (!words.length) return;
    const t0 = words[0].t_start;
    const t1 = Math.max(words[words.length - 1].t_end, t0 + 0.5);
    const pron = (nmm.info && nmm.info.pronouns) || [];
    words.forEach((w) => {
      const isP = w.pronoun !== undefined ? w.pronoun : pron.indexOf(w.text.toLowerCase()) >= 0;
      const s = document.createElement("span");
      s.className = isP ? "word pronoun" : "word";
      s.textContent = w.text;
      if (isP) {
        const m = document.createElement("span");
        m.className = "mark";
        m.textContent = " @" + w.t_start.toFixed(1) + "s" + (w.object ? " \u2192 " + w.object : "");
        s.appendChild(m);
        const tick = document.createElement("div");
        tick.className = "tick";
        tick.style.left = (100 * (w.t_start - t0) / (t1 - t0)).toFixed(1) + "%";
        const lab = document.createElement("span");
        lab.textContent = w.text + (w.object ? " = " + w.object : "");
        tick.appendChild(lab);
        tl.appendChild(tick);
      }
      p.appendChild(s);
      p.appendChild(document.createTextNode(" "));
    });
  }

  function describeSub(s) {
    let t = s.action;
    if (s.object) t += " " + s.object;
    else if (s.class) t += " " + (s.colour ? s.colour + " " : "") + s.class + "?";
    if (s.pronoun) t += "   [\u201C" + s.pronoun + "\u201D at " + Number(s.pronoun_t).toFixed(1) + " s]";
    const m = s.metric || {};
    Object.keys(m).forEach((k) => { t += "  " + k + "=" + m[k]; });
    if (!s.object && s.candidates && s.candidates.length)
      t += "  candidates: " + s.candidates.map((c) => c.object).join(", ");
    return t;
  }

  let programSteps = [];
  function onEvent(kind, p, t, replay) {
    const log = $("log");
    log.insertBefore(li((t !== undefined ? t.toFixed(2) + "  " : "") + kind + "  " +
      JSON.stringify(p).slice(0, 160)), log.firstChild);
    while (log.childNodes.length > 200) log.removeChild(log.lastChild);
    if (kind === "command_start") {
      liveWords = []; renderTranscript(liveWords);
      $("sequence").textContent = "";
    } else if (kind === "word") {
      liveWords.push({ text: p.text, t_start: p.t_start, t_end: p.t_end });
      renderTranscript(liveWords);
    } else if (kind === "outcome_view") {
      renderTranscript(p.transcript);
      const seq = $("sequence"); seq.textContent = "";
      p.sequence.forEach((s, i) => seq.appendChild(li("C" + (i + 1) + ": " + describeSub(s))));
      seq.appendChild(li("\u03C9 (" + (p.verdict === "ok" ? "complete" : p.verdict) + ")"));
      const prog = $("program"); prog.textContent = "";
      programSteps = p.program_words;
      p.program_words.forEach((w, i) => prog.appendChild(li(w + "   [" + p.program[i].skill + "]")));
      const v = $("verdict");
      v.textContent = p.verdict_words;
      v.className = "verdict " + p.verdict;
      if (!replay) { $("progress").textContent = ""; $("outcome").textContent = ""; }
    } else if (kind === "execute") {
      const pr = $("progress"); pr.textContent = "";
      p.program.forEach((s, i) => pr.appendChild(li((programSteps[i] || s.skill), "pending")));
      $("outcome").textContent = "";
    } else if (kind === "step") {
      const items = $("progress").children;
      for (let i = 0; i < items.length; i++) {
        if (i < p.index) items[i].className = "done";
        else if (i === p.index) items[i].className = "running";
      }
    } else if (kind === "result_view") {
      const items = $("progress").children;
      p.steps.forEach((s) => {
        if (items[s.index]) {
          items[s.index].className = s.ok ? "done" : "failed";
          items[s.index].textContent = (programSteps[s.index] || s.skill) + ": " + s.message;
        }
      });
      $("outcome").textContent = (p.status === "succeeded" ? "Done: " : p.status === "stopped"
        ? "Stopped: " : "Failed: ") + p.message;
      $("outcome").className = "big " + p.status;
    } else if (kind === "stop_report") {
      nmm.stopReports.push(p);
      $("outcome").textContent += "  (arm halted " + p.latency_ms + " ms after STOP, simulated time)";
    } else if (kind === "notice") {
      if (!replay) setStatus(p.text);
      if (p.text && p.text.indexOf("speech") >= 0) $("micstatus").textContent = p.text;
    } else if (kind === "robot_says") {
      if (!replay) $("robotsays").textContent = p.text;
    } else if (kind === "speech_audio") {
      if (!replay && voiceBox.checked && voice.ctx) playSpeech(p);
    } else if (kind === "said") {
      liveWords = [];
    }
  }

  connect();
})();
