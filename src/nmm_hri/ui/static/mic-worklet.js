/* AudioWorklet: microphone samples -> 16 kHz mono 16-bit PCM chunks (~100 ms) to the page.
   A windowed-sinc low-pass (cut-off 0.9 x the target Nyquist) before decimating: without
   it, speech energy above 8 kHz folds back into the band the recogniser listens to. */
class Pcm16Capture extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.ratio = sampleRate / ((options.processorOptions || {}).targetRate || 16000);
    const taps = 31, fc = 0.45 / this.ratio;  // cut-off, cycles per input sample
    this.h = new Float32Array(taps);
    let sum = 0;
    for (let i = 0; i < taps; i++) {
      const k = i - (taps - 1) / 2;
      const sinc = k === 0 ? 2 * fc : Math.sin(2 * Math.PI * fc * k) / (Math.PI * k);
      const w = 0.54 - 0.46 * Math.cos(2 * Math.PI * i / (taps - 1));  // Hamming
      this.h[i] = sinc * w; sum += this.h[i];
    }
    for (let i = 0; i < taps; i++) this.h[i] /= sum;  // unity gain at DC
    this.hist = new Float32Array(taps);  // the last `taps` input samples, a ring
    this.at = 0;
    this.pos = 0;
    this.out = [];
  }
  process(inputs) {
    const ch = inputs[0] && inputs[0][0];
    if (ch) {
      const h = this.h, hist = this.hist, n = h.length;
      for (let j = 0; j < ch.length; j++) {
        hist[this.at] = ch[j];
        this.at = (this.at + 1) % n;
        if (this.pos <= j) {  // an output sample falls on this input sample
          let acc = 0;
          for (let i = 0; i < n; i++) acc += h[i] * hist[(this.at + i) % n];
          const s = Math.max(-1, Math.min(1, acc));
          this.out.push(s < 0 ? s * 0x8000 : s * 0x7fff);
          this.pos += this.ratio;
        }
      }
      this.pos -= ch.length;
      if (this.out.length >= 1600) {
        const pcm = Int16Array.from(this.out);
        this.port.postMessage(pcm.buffer, [pcm.buffer]);
        this.out = [];
      }
    }
    return true;
  }
}
registerProcessor("pcm16-capture", Pcm16Capture);
