// watchbot_pantilt.ino - wbtm pan/tilt + laser firmware, protocol version 1.
//
// Implements docs/protocol.md exactly: line-based ASCII, one reply per command, a ready banner
// after reset, a laser watchdog. Hardware: Arduino Uno/Nano, two hobby servos (pan on pin 9,
// tilt on pin 10, powered from a separate 5-6 V supply with a common ground), a laser diode
// module switched by an NPN transistor / logic-level MOSFET on pin 7 (HIGH = on).
//
// Commands: "M <pan> <tilt>" (centidegrees), "P", "L 1", "L 0", "H".
// Replies:  "OK", "P <pan> <tilt> <laser> <moving>", "ERR <code> <word>", "READY WBPT 1".

#include <Servo.h>
#include <avr/wdt.h>

// ---- configuration -------------------------------------------------------------------------
const long BAUD = 115200;
const uint8_t PAN_PIN = 9;
const uint8_t TILT_PIN = 10;
const uint8_t LASER_PIN = 7;
const long PAN_MIN = -9000, PAN_MAX = 9000;     // centidegrees, the servo's usable range
const long TILT_MIN = -4500, TILT_MAX = 4500;
const int PAN_SIGN = 1, TILT_SIGN = 1;          // flip to match the mounting (pan + = right)
const long CENTER_US = 1500;
const long US_PER_DEG = 10;                     // pulse width per degree
const long SLEW_DEG_S = 300;                    // commanded slew rate
const unsigned long WATCHDOG_MS = 1000;         // laser off without a command for this long
const uint8_t MAX_LINE = 32;                    // bytes including '\n'
const unsigned long TICK_MS = 10;               // servo update period

// ---- state ---------------------------------------------------------------------------------
Servo panServo, tiltServo;
long panCur = 0, tiltCur = 0;                   // centidegrees, the slewed position
long panTgt = 0, tiltTgt = 0;
bool laserOn = false;
unsigned long lastCommandMs = 0, lastTickMs = 0;
char line[MAX_LINE];
uint8_t lineLen = 0;
bool discarding = false;                        // inside the rest of an overlong line

void setLaser(bool on) {
  laserOn = on;
  digitalWrite(LASER_PIN, on ? HIGH : LOW);
}

long toMicros(long cdeg, int sign) {
  return CENTER_US + (sign * cdeg * US_PER_DEG) / 100;
}

void writeServos() {
  panServo.writeMicroseconds((int)toMicros(panCur, PAN_SIGN));
  tiltServo.writeMicroseconds((int)toMicros(tiltCur, TILT_SIGN));
}

void reply(const char *s) {
  Serial.print(s);
  Serial.print('\n');
}

void replyError(uint8_t code, const char *word) {
  Serial.print("ERR ");
  Serial.print(code);
  Serial.print(' ');
  Serial.print(word);
  Serial.print('\n');
}

// Parse a canonical integer: optional '-', no leading zeros, at most 5 digits.
// Returns a pointer past it, or NULL if malformed.
const char *parseInt(const char *p, long *out) {
  bool neg = false;
  if (*p == '-') { neg = true; p++; }
  if (*p < '0' || *p > '9') return NULL;
  if (*p == '0' && p[1] >= '0' && p[1] <= '9') return NULL;
  long v = 0;
  uint8_t n = 0;
  while (*p >= '0' && *p <= '9') {
    if (++n > 5) return NULL;
    v = v * 10 + (*p - '0');
    p++;
  }
  *out = neg ? -v : v;
  return p;
}

void handleLine(char *s) {
  lastCommandMs = millis();  // any complete line feeds the watchdog
  char c = s[0];
  if (c == 'H' && s[1] == '\0') { reply("OK"); return; }
  if (c == 'P' && s[1] == '\0') {
    bool moving = panCur != panTgt || tiltCur != tiltTgt;
    Serial.print("P ");
    Serial.print(panCur);
    Serial.print(' ');
    Serial.print(tiltCur);
    Serial.print(' ');
    Serial.print(laserOn ? 1 : 0);
    Serial.print(' ');
    Serial.print(moving ? 1 : 0);
    Serial.print('\n');
    return;
  }
  if (c == 'L' && s[1] == ' ' && (s[2] == '0' || s[2] == '1') && s[3] == '\0') {
    setLaser(s[2] == '1');
    reply("OK");
    return;
  }
  if (c == 'M' && s[1] == ' ') {
    long pan, tilt;
    const char *p = parseInt(s + 2, &pan);
    if (p == NULL || *p != ' ') { replyError(2, "argument"); return; }
    p = parseInt(p + 1, &tilt);
    if (p == NULL || *p != '\0') { replyError(2, "argument"); return; }
    if (pan < PAN_MIN || pan > PAN_MAX || tilt < TILT_MIN || tilt > TILT_MAX) {
      replyError(3, "range");
      return;
    }
    panTgt = pan;
    tiltTgt = tilt;
    reply("OK");
    return;
  }
  if (c == 'M' || c == 'L' || c == 'P' || c == 'H') { replyError(2, "argument"); return; }
  replyError(1, "unknown");
}

void readSerial() {
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (discarding) {
      if (c == '\n') discarding = false;
      continue;
    }
    if (c == '\n') {
      if (lineLen > 0 && line[lineLen - 1] == '\r') lineLen--;
      line[lineLen] = '\0';
      handleLine(line);
      lineLen = 0;
    } else if (lineLen >= MAX_LINE - 1) {
      // 31 characters and still no '\n': the line is too long
      lastCommandMs = millis();
      replyError(4, "overlong");
      lineLen = 0;
      discarding = true;
    } else {
      line[lineLen++] = c;
    }
  }
}

long stepToward(long cur, long tgt, long maxStep) {
  if (tgt > cur) return (tgt - cur > maxStep) ? cur + maxStep : tgt;
  return (cur - tgt > maxStep) ? cur - maxStep : tgt;
}

void setup() {
  pinMode(LASER_PIN, OUTPUT);
  setLaser(false);
  panServo.attach(PAN_PIN);
  tiltServo.attach(TILT_PIN);
  writeServos();
  Serial.begin(BAUD);
  wdt_enable(WDTO_250MS);
  lastCommandMs = millis();
  lastTickMs = millis();
  reply("READY WBPT 1");
}

void loop() {
  wdt_reset();
  readSerial();
  unsigned long now = millis();
  if (laserOn && now - lastCommandMs > WATCHDOG_MS) setLaser(false);
  if (now - lastTickMs >= TICK_MS) {
    long maxStep = SLEW_DEG_S * 100 * (long)(now - lastTickMs) / 1000;  // centidegrees
    lastTickMs = now;
    panCur = stepToward(panCur, panTgt, maxStep);
    tiltCur = stepToward(tiltCur, tiltTgt, maxStep);
    writeServos();
  }
}
