/* The robot board's pins, as pinmap.toml lists them (tests/firmware/test_robot_pinmap.py checks that
 * every pin here is the one the map names). The vectors are tied to the pins: INT2-INT5 for the
 * encoders' A channels, PCINT0 (PORTB) for their B channels and the third echo line, ICP4/ICP5 for
 * the other two echo lines; see PINMAP.md. */
#pragma once
#include <avr/io.h>

/* encoders, wheel order FL, FR, RL, RR: A on INT2 (D2), INT3 (D3), INT4 (E4), INT5 (E5) */
#define ENC0_A_PIN PIND
#define ENC0_A_BIT 2
#define ENC1_A_PIN PIND
#define ENC1_A_BIT 3
#define ENC2_A_PIN PINE
#define ENC2_A_BIT 4
#define ENC3_A_PIN PINE
#define ENC3_A_BIT 5
/* B on PB0..PB3 (PCINT0..3) */
#define ENC0_B_PIN PINB
#define ENC0_B_BIT 0
#define ENC1_B_PIN PINB
#define ENC1_B_BIT 1
#define ENC2_B_PIN PINB
#define ENC2_B_BIT 2
#define ENC3_B_PIN PINB
#define ENC3_B_BIT 3
#define ENC_B_MASK 0x0F /* PCMSK0 bits of the B channels */

/* rangers: TRIG on PA0..PA5 (ranger i on bit i) */
#define RANGER_TRIG_PORT PORTA
#define RANGER_TRIG_DDR DDRA
#define RANGER_TRIG_BIT0 0
/* echo lines, each shared by one ranger of each group: line 0 = PL0 (ICP4), line 1 = PL1 (ICP5),
 * line 2 = PB5 (PCINT5, timed by Timer1) */
#define ECHO0_PIN PINL
#define ECHO0_BIT 0
#define ECHO1_PIN PINL
#define ECHO1_BIT 1
#define ECHO2_PIN PINB
#define ECHO2_BIT 5
/* groups fired together: group g = rangers {g, g + 2, g + 4}; ranger i listens on echo line i / 2 */

/* motor drivers: PWM on OC2A (PB4), OC2B (PH6), OC0B (PG5), OC3A (PE3); IN1/IN2 on PORTC */
#define MOTOR0_PWM_DDR DDRB
#define MOTOR0_PWM_BIT 4
#define MOTOR1_PWM_DDR DDRH
#define MOTOR1_PWM_BIT 6
#define MOTOR2_PWM_DDR DDRG
#define MOTOR2_PWM_BIT 5
#define MOTOR3_PWM_DDR DDRE
#define MOTOR3_PWM_BIT 3
#define MOTOR_DIR_PORT PORTC
#define MOTOR_DIR_DDR DDRC
/* wheel w: IN1 = PC(2w), IN2 = PC(2w+1) */

/* IMU (BNO055 class) on TWI: SCL PD0, SDA PD1 */
#define IMU_TWI_ADDR 0x28

/* battery: ADC0 (PF0) through a divider of 4 (the 4S pack's 16.8 V -> 4.2 V), AVcc = 5.000 V reference */
#define BATTERY_ADC_CHANNEL 0
#define BATTERY_DIVIDER 4
#define BATTERY_VREF_MV 5000
