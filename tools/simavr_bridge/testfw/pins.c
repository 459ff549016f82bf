/* Test firmware for the bridge's pins (pins.c): stamps input edges, pulses a TRIG pin, times the
 * echo by input capture, reads and writes a TWI slave, writes OCR2A, reads the ADC.
 *
 * Independent of the real firmware so the bridge's pin emulation is tested on its own.
 * UART0 500000 baud (as echo.c). Timer1 and Timer4 free-run at prescaler 1. After set-up it raises
 * PC0 (a sync marker the rig watches) and sends 'B'; then it sleeps between interrupts and answers
 * one-byte commands:
 *   'D'          dump the stamps taken since the last dump: u8 n, then n x (u16 stamp, u8 tag)
 *                  tag 0x20|level: INT2 (PD2) edge, TCNT1 read first thing in its ISR
 *                  tag 0x10|level: PCINT0 (PB0) change, TCNT1 read first thing in its ISR
 *                  tag 0x40|ices:  ICP4 (PL0) capture, ICR4 (latched by the timer hardware)
 *   'T' u16 n    TRIG pulse on PA0 at least n cycles long (busy-waits on TCNT1); sends u16 TCNT1 at its
 *                falling edge
 *   'W'          200 writes to PORTB and DDRB (bit 7), then sends PINB (the pull-up on PB0 is on)
 *   'P' v        writes OCR2A = v right after reading TCNT1 (Timer2 Fast PWM, prescaler 64); sends that u16
 *                TCNT1, then OCR2A read back (the timer's own write handler still stored it)
 *   'I' r n      TWI: reads n bytes from register r of the slave at 0x28 (interrupt-driven, repeated
 *                start); sends u8 status (0 ok, else the TWSR that failed), then n bytes
 *   'w' r v      TWI: writes v to register r; sends u8 status
 *   'A' ch       ADC channel ch against AVcc; sends u16
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>

#define RING 64 /* power of two */
static volatile uint8_t rx_ring[RING];
static volatile uint8_t rx_head, rx_tail;

#define STAMPS 240
static volatile uint16_t stamp[STAMPS];
static volatile uint8_t stamp_tag[STAMPS];
static volatile uint8_t n_stamps;

ISR(USART0_RX_vect) {
  uint8_t b = UDR0;
  uint8_t next = (uint8_t)((rx_head + 1) & (RING - 1));
  if (next != rx_tail) {
    rx_ring[rx_head] = b;
    rx_head = next;
  }
}

static void push(uint16_t t, uint8_t tag) {
  if (n_stamps < STAMPS) {
    stamp[n_stamps] = t;
    stamp_tag[n_stamps] = tag;
    n_stamps++;
  }
}

ISR(INT2_vect) {
  uint16_t t = TCNT1;
  push(t, 0x20 | ((PIND >> 2) & 1));
}

ISR(PCINT0_vect) {
  uint16_t t = TCNT1;
  push(t, 0x10 | (PINB & 1));
}

ISR(TIMER4_CAPT_vect) {
  uint16_t t = ICR4;
  uint8_t ices = (TCCR4B >> ICES4) & 1;
  push(t, 0x40 | ices);
  TCCR4B ^= _BV(ICES4); /* the other edge next */
}

/* ---- TWI master, interrupt-driven (simavr 1.6: polling TWINT does not work) ---- */
static volatile uint8_t twi_tx[2], twi_tx_n, twi_tx_i, twi_rx[32], twi_rx_n, twi_rx_i, twi_done, twi_reading;
#define SLA 0x28
#define TWCR_GO (_BV(TWINT) | _BV(TWEN) | _BV(TWIE))

ISR(TWI_vect) {
  uint8_t st = TWSR & 0xF8;
  switch (st) {
    case 0x08: case 0x10: /* (repeated) START */
      TWDR = (uint8_t)(SLA << 1 | twi_reading);
      TWCR = TWCR_GO;
      break;
    case 0x18: case 0x28: /* SLA+W acked (simavr 1.6 reports 0x28 for it) or data acked */
      if (twi_tx_i < twi_tx_n) {
        TWDR = twi_tx[twi_tx_i++];
        TWCR = TWCR_GO;
      } else if (twi_rx_n) {
        twi_reading = 1;
        TWCR = TWCR_GO | _BV(TWSTA);
      } else {
        TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
        twi_done = 1;
      }
      break;
    case 0x40: /* SLA+R acked */
      TWCR = twi_rx_n > 1 ? TWCR_GO | _BV(TWEA) : TWCR_GO;
      break;
    case 0x50: /* byte received, acked */
      twi_rx[twi_rx_i++] = TWDR;
      TWCR = twi_rx_i + 1 < twi_rx_n ? TWCR_GO | _BV(TWEA) : TWCR_GO;
      break;
    case 0x58: /* last byte received, nacked */
      twi_rx[twi_rx_i++] = TWDR;
      TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
      twi_done = 1;
      break;
    default: /* a NAK or an error: stop and report the status */
      TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
      twi_done = st ? st : 0xFF;
  }
}

static uint8_t twi_run(uint8_t reg, uint8_t *val, uint8_t n_read) {
  twi_tx[0] = reg;
  twi_tx_n = val ? 2 : 1;
  if (val) twi_tx[1] = *val;
  twi_tx_i = 0;
  twi_rx_n = n_read;
  twi_rx_i = 0;
  twi_reading = 0;
  twi_done = 0;
  TWCR = TWCR_GO | _BV(TWSTA);
  while (!twi_done) {
  }
  return twi_done == 1 ? 0 : twi_done;
}

static void tx(uint8_t b) {
  while (!(UCSR0A & _BV(UDRE0))) {
  }
  UDR0 = b;
}

static void tx16(uint16_t v) {
  tx((uint8_t)v);
  tx((uint8_t)(v >> 8));
}

static uint8_t rx(void) {
  for (;;) {
    cli();
    if (rx_head != rx_tail) {
      uint8_t b = rx_ring[rx_tail];
      rx_tail = (uint8_t)((rx_tail + 1) & (RING - 1));
      sei();
      return b;
    }
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
}

int main(void) {
  UCSR0A = _BV(U2X0);
  UBRR0H = 0;
  UBRR0L = 3;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
  TCCR1A = 0;
  TCCR1B = _BV(CS10);
  TCCR4A = 0;
  TCCR4B = _BV(CS40) | _BV(ICES4); /* rising edge first */
  TIMSK4 = _BV(ICIE4);
  EICRA = _BV(ISC20);  /* INT2: any edge */
  EIMSK = _BV(INT2);
  PORTB = _BV(PB0);    /* pull-up on the encoder-style input PB0 */
  PCMSK0 = _BV(PCINT0);
  PCICR = _BV(PCIE0);
  DDRA = _BV(PA0);     /* TRIG */
  DDRB |= _BV(PB4);    /* OC2A */
  TCCR2A = _BV(COM2A1) | _BV(WGM21) | _BV(WGM20); /* Fast PWM, non-inverting */
  TCCR2B = _BV(CS22);  /* prescaler 64 */
  TWBR = 12;           /* 400 kHz on the chip (simavr 1.6 takes 9 us per byte whatever TWBR says) */
  TWCR = _BV(TWEN);
  ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
  set_sleep_mode(SLEEP_MODE_IDLE);
  DDRC = _BV(PC0);
  PORTC = _BV(PC0); /* sync marker */
  sei();
  tx('B');
  for (;;) {
    uint8_t op = rx();
    switch (op) {
      case 'D': {
        cli();
        uint8_t n = n_stamps;
        sei();
        tx(n);
        for (uint8_t i = 0; i < n; i++) {
          tx16(stamp[i]);
          tx(stamp_tag[i]);
        }
        cli();
        n_stamps = 0;
        sei();
        break;
      }
      case 'T': {
        uint16_t n = rx();
        n |= (uint16_t)rx() << 8;
        uint16_t t0 = TCNT1;
        PORTA |= _BV(PA0);
        while ((uint16_t)(TCNT1 - t0) < n) {
        }
        PORTA &= (uint8_t)~_BV(PA0);
        tx16(TCNT1);
        break;
      }
      case 'W':
        DDRB |= _BV(PB7);
        for (uint8_t i = 0; i < 100; i++) {
          PORTB ^= _BV(PB7);
          DDRB ^= _BV(PB6);
        }
        tx(PINB);
        break;
      case 'P': {
        uint8_t v = rx();
        uint16_t t = TCNT1;
        OCR2A = v;
        tx16(t);
        tx(OCR2A);
        break;
      }
      case 'I': {
        uint8_t r = rx(), n = rx();
        if (n > sizeof twi_rx) n = sizeof twi_rx;
        uint8_t st = twi_run(r, 0, n);
        tx(st);
        for (uint8_t i = 0; i < n; i++) tx(twi_rx[i]);
        break;
      }
      case 'w': {
        uint8_t r = rx(), v = rx();
        tx(twi_run(r, &v, 0));
        break;
      }
      case 'A': {
        uint8_t ch = rx();
        ADMUX = _BV(REFS0) | (ch & 7);
        ADCSRA |= _BV(ADSC);
        while (ADCSRA & _BV(ADSC)) {
        }
        tx16(ADC);
        break;
      }
      default: tx('?');
    }
  }
}
