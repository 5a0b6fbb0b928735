/* AudioWorklet: microphone samples -> 16 kHz mono 16-bit PCM chunks (~100 ms) to the page. */
class Pcm16Capture extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.ratio = sampleRate / ((options.processorOptions || {}).targetRate || 16000);
    this.pos = 0;
    this.out = [];
  }
  process(inputs) {
    const ch = inputs[0] && inputs[0][0];
    if (ch) {
      while (this.pos < ch.length) {
        const s = Math.max(-1, Math.min(1, ch[Math.floor(this.pos)]));
        this.out.push(s < 0 ? s * 0x8000 : s * 0x7fff);
        this.pos += this.ratio;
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
