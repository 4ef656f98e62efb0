// lpvox preview: the page's clock, its mouths and its scrolling timeline. Everything it reads is
// in the page (the data block, the audio and the spectrogram as data: URLs); it asks nothing of
// the network.
(function () {
  "use strict";
  const data = JSON.parse(document.getElementById("lpvox-data").textContent);
  const duration = data.duration;
  const fps = data.fps;
  const audios = Array.from(document.querySelectorAll("audio.track"));
  const mouths = [
    { el: document.getElementById("mouth"), label: document.getElementById("mouth-label"), cues: data.cues },
  ];
  if (data.second) {
    mouths.push({ el: document.getElementById("mouth2"), label: document.getElementById("mouth2-label"), cues: data.second.cues });
  }
  const playButton = document.getElementById("play");
  const scrub = document.getElementById("scrub");
  const clock = document.getElementById("clock");
  const timeline = document.getElementById("timeline");
  const overview = document.getElementById("overview");
  const spectrogram = document.getElementById("spectrogram");
  const WINDOW_S = 4.0; // seconds of timeline on screen, the playhead in the middle

  let time = 0; // the page's clock, seconds
  let active = 0; // the audio track playing
  let playing = false;

  // The shape of the cue covering t: the last cue starting at or before t, if t is before its
  // end; rest (X) outside every cue.
  function shapeAt(cues, t) {
    let lo = 0, hi = cues.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (cues[mid][0] <= t) lo = mid + 1; else hi = mid;
    }
    const c = cues[lo - 1];
    return c && t < c[1] ? c[2] : "X";
  }

  function clamp(t) {
    return Math.min(Math.max(t, 0), duration);
  }

  function render() {
    const shown = time.toFixed(3);
    for (const m of mouths) {
      const shape = shapeAt(m.cues, time);
      if (m.el.dataset.shape !== shape) m.el.dataset.shape = shape;
      m.el.dataset.time = shown;
      m.label.textContent = shape;
    }
    scrub.value = String(time);
    clock.textContent = shown + " / " + duration.toFixed(3) + " s";
    drawTimeline();
    drawOverview();
  }

  function seek(t) {
    time = clamp(t);
    for (const a of audios) {
      if (a.readyState >= 1 && Math.abs(a.currentTime - time) > 1e-3) a.currentTime = time;
    }
    render();
  }

  function tick() {
    if (!playing) return;
    const a = audios[active];
    time = clamp(a.currentTime);
    render();
    requestAnimationFrame(tick);
  }

  function play() {
    const a = audios[active];
    if (time >= duration - 1e-3) seek(0);
    if (Math.abs(a.currentTime - time) > 1e-3) a.currentTime = time;
    playing = true;
    playButton.textContent = "Pause";
    const started = a.play();
    if (started && started.catch) {
      started.catch(function (e) {
        playing = false;
        playButton.textContent = "Play";
        clock.textContent = "cannot play: " + e.message;
      });
    }
    requestAnimationFrame(tick);
  }

  function pause() {
    playing = false;
    for (const a of audios) a.pause();
    playButton.textContent = "Play";
    time = clamp(audios[active].currentTime);
    render();
  }

  function toggle() {
    if (playing) pause(); else play();
  }

  // One animation frame (1/fps s) back or forward, on the frame grid.
  function step(frames) {
    if (playing) pause();
    const n = Math.round(time * fps) + frames;
    seek(n / fps);
  }

  for (const a of audios) {
    a.addEventListener("loadedmetadata", function () {
      if (Math.abs(a.currentTime - time) > 1e-3) a.currentTime = time;
    });
    a.addEventListener("ended", function () {
      if (a === audios[active]) {
        pause();
        seek(duration);
      }
    });
  }

  playButton.addEventListener("click", toggle);
  scrub.addEventListener("input", function () {
    seek(parseFloat(scrub.value));
  });
  for (const input of document.querySelectorAll("input[name=track]")) {
    input.addEventListener("change", function () {
      const was = playing;
      if (was) pause();
      active = parseInt(input.value, 10);
      seek(time);
      if (was) play();
    });
  }
  document.addEventListener("keydown", function (e) {
    if (e.target && e.target.tagName === "INPUT" && e.target.type !== "range") return;
    if (e.key === " " || e.code === "Space") {
      e.preventDefault();
      toggle();
    } else if (e.key === "ArrowRight") {
      e.preventDefault();
      step(1);
    } else if (e.key === "ArrowLeft") {
      e.preventDefault();
      step(-1);
    }
  });

  // page.html#t=1.50 opens at 1.50 s.
  function fromHash() {
    const m = /(?:^#|&)t=([0-9]*\.?[0-9]+)/.exec(location.hash);
    if (m) {
      if (playing) pause();
      seek(parseFloat(m[1]));
    }
  }
  window.addEventListener("hashchange", fromHash);

  // The timeline: the spectrogram, the phonetic script, the cue strips and the face tracks
  // around the playhead.
  const TRACKS = [
    ["jawOpen", "jaw open", "#d62728"],
    ["lipWidth", "lip width", "#1f77b4"],
    ["lipRounding", "lip rounding", "#9467bd"],
    ["lowerLipTuck", "lower-lip tuck", "#2ca02c"],
    ["lipClosure", "lip closure", "#8c564b"],
  ];

  function sizeCanvas(canvas) {
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * ratio));
    const h = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    return { ctx: ctx, w: canvas.clientWidth, h: canvas.clientHeight };
  }

  function strip(ctx, segments, colours, x, y, h, t0, t1, w) {
    ctx.font = "12px sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    for (const s of segments) {
      if (s[1] < t0 || s[0] > t1) continue;
      const xa = x(s[0]), xb = x(s[1]);
      ctx.fillStyle = colours[s[2]] || "#ccc";
      ctx.fillRect(xa, y, xb - xa, h);
      ctx.strokeStyle = "rgba(0,0,0,0.25)";
      ctx.strokeRect(xa + 0.5, y + 0.5, xb - xa, h - 1);
      const label = String(s[2]);
      if (ctx.measureText(label).width + 4 < xb - xa) {
        ctx.fillStyle = "#1e1e1e";
        ctx.fillText(label, Math.min(Math.max((xa + xb) / 2, 12), w - 12), y + h / 2);
      }
    }
  }

  function drawTimeline() {
    const { ctx, w, h } = sizeCanvas(timeline);
    ctx.clearRect(0, 0, w, h);
    const t0 = time - WINDOW_S / 2, t1 = time + WINDOW_S / 2;
    const x = function (t) { return (t - t0) / WINDOW_S * w; };
    const specH = Math.round(h * 0.42), stripH = 22;
    // Spectrogram: the part of the image under the window.
    if (spectrogram && spectrogram.complete && spectrogram.naturalWidth > 0) {
      const a = Math.max(t0, 0), b = Math.min(t1, duration);
      if (b > a) {
        const iw = spectrogram.naturalWidth;
        const sx = a / duration * iw, sw = (b - a) / duration * iw;
        ctx.imageSmoothingEnabled = false;
        ctx.drawImage(spectrogram, sx, 0, Math.max(sw, 1e-3), spectrogram.naturalHeight, x(a), 0, x(b) - x(a), specH);
      }
    }
    let y = specH + 4;
    strip(ctx, data.phonemes, data.classColours, x, y, stripH, t0, t1, w);
    y += stripH + 3;
    strip(ctx, data.cues, data.shapeColours, x, y, stripH, t0, t1, w);
    y += stripH + 3;
    if (data.second) {
      strip(ctx, data.second.cues, data.shapeColours, x, y, stripH, t0, t1, w);
      y += stripH + 3;
    }
    // Face tracks, one value per animation frame, 0 at the foot and 1 at the top.
    const top = y + 4, bottom = h - 16;
    ctx.strokeStyle = "#ddd";
    ctx.strokeRect(0.5, top + 0.5, w - 1, bottom - top);
    const tracks = data.tracks;
    const first = Math.max(0, Math.floor(t0 * tracks.fps) - 1);
    const last = Math.min(tracks.jawOpen.length - 1, Math.ceil(t1 * tracks.fps) + 1);
    TRACKS.forEach(function (tr, k) {
      const values = tracks[tr[0]];
      ctx.strokeStyle = tr[2];
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      for (let i = first; i <= last; i++) {
        const px = x((i + 0.5) / tracks.fps);
        const py = bottom - values[i] * (bottom - top);
        if (i === first) ctx.moveTo(px, py); else ctx.lineTo(px, py);
      }
      ctx.stroke();
      ctx.fillStyle = tr[2];
      ctx.textAlign = "left";
      ctx.textBaseline = "alphabetic";
      ctx.fillText(tr[1], 6 + k * 110, h - 3);
    });
    ctx.lineWidth = 1;
    // Seconds ticks and the playhead.
    ctx.fillStyle = "#444";
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (let s = Math.ceil(t0); s <= t1; s++) {
      if (s < 0 || s > duration) continue;
      ctx.fillRect(x(s), specH - 6, 1, 6);
      ctx.fillText(s + " s", x(s), specH - 20);
    }
    ctx.fillStyle = "rgba(220,0,0,0.9)";
    ctx.fillRect(Math.round(w / 2) - 1, 0, 2, h);
  }

  function drawOverview() {
    const { ctx, w, h } = sizeCanvas(overview);
    ctx.clearRect(0, 0, w, h);
    if (spectrogram && spectrogram.complete && spectrogram.naturalWidth > 0) {
      ctx.imageSmoothingEnabled = true;
      ctx.drawImage(spectrogram, 0, 0, w, h - 8);
    }
    for (const c of data.cues) {
      ctx.fillStyle = data.shapeColours[c[2]];
      ctx.fillRect(c[0] / duration * w, h - 8, Math.max((c[1] - c[0]) / duration * w, 1), 8);
    }
    ctx.fillStyle = "rgba(220,0,0,0.9)";
    ctx.fillRect(Math.round(time / duration * w) - 1, 0, 2, h);
  }

  // Clicking or dragging on the overview or the timeline scrubs.
  function scrubber(canvas, toTime) {
    let down = false;
    canvas.addEventListener("pointerdown", function (e) {
      down = true;
      if (playing) pause();
      seek(toTime(e));
    });
    canvas.addEventListener("pointermove", function (e) {
      if (down) seek(toTime(e));
    });
    window.addEventListener("pointerup", function () { down = false; });
  }
  scrubber(overview, function (e) {
    const r = overview.getBoundingClientRect();
    return (e.clientX - r.left) / r.width * duration;
  });
  scrubber(timeline, function (e) {
    const r = timeline.getBoundingClientRect();
    return time + ((e.clientX - r.left) / r.width - 0.5) * WINDOW_S;
  });

  if (spectrogram) spectrogram.addEventListener("load", render);
  window.addEventListener("resize", render);
  // The page's own clock, for programs driving it: lpvoxPreview.seek(t), .time(), .play().
  window.lpvoxPreview = {
    seek: seek,
    time: function () { return time; },
    play: play,
    pause: pause,
    shapeAt: function (t, which) { return shapeAt(mouths[which || 0].cues, t); },
  };
  render();
  fromHash();
})();
