name: wide
version: "1"
stages:
  - name: s
    rules:
      - id: r0
        when: length > 0 or contrast > 0 or steepness > 0 or mos > 0
        then: [reject]
      - id: r1
        when: length > 1 or contrast > 1 or steepness > 1 or mos > 1
        then: [reject]
      - id: r2
        when: length > 2 or contrast > 2 or steepness > 2 or mos > 2
        then: [reject]
      - id: r3
        when: length > 3 or contrast > 3 or steepness > 3 or mos > 3
        then: [reject]
      - id: r4
        when: length > 4 or contrast > 4 or steepness > 4 or mos > 4
        then: [reject]
      - id: r5
        when: length > 5 or contrast > 5 or steepness > 5 or mos > 5
        then: [reject]
      - id: r6
        when: length > 6 or contrast > 6 or steepness > 6 or mos > 6
        then: [reject]
      - id: r7
        when: length > 7 or contrast > 7 or steepness > 7 or mos > 7
        then: [reject]
      - id: r8
        when: length > 8 or contrast > 8 or steepness > 8 or mos > 8
        then: [reject]
      - id: r9
        when: length > 9 or contrast > 9 or steepness > 9 or mos > 9
        then: [reject]
      - id: r10
        when: length > 10 or contrast > 10 or steepness > 10 or mos > 10
        then: [reject]
      - id: r11
        when: length > 11 or contrast > 11 or steepness > 11 or mos > 11
        then: [reject]
      - id: r12
        when: length > 12 or contrast > 12 or steepness > 12 or mos > 12
        then: [reject]
      - id: r13
        when: length > 13 or contrast > 13 or steepness > 13 or mos > 13
        then: [reject]
      - id: r14
        when: length > 14 or contrast > 14 or steepness > 14 or mos > 14
        then: [reject]
      - id: r15
        when: length > 15 or contrast > 15 or steepness > 15 or mos > 15
        then: [reject]
      - id: r16
        when: length > 16 or contrast > 16 or steepness > 16 or mos > 16
        then: [reject]
      - id: r17
        when: length > 17 or contrast > 17 or steepness > 17 or mos > 17
        then: [reject]
      - id: r18
        when: length > 18 or contrast > 18 or steepness > 18 or mos > 18
        then: [reject]
      - id: r19
        when: length > 19 or contrast > 19 or steepness > 19 or mos > 19
        then: [reject]
      - id: r20
        when: length > 20 or contrast > 20 or steepness > 20 or mos > 20
        then: [reject]
      - id: r21
        when: length > 21 or contrast > 21 or steepness > 21 or mos > 21
        then: [reject]
      - id: r22
        when: length > 22 or contrast > 22 or steepness > 22 or mos > 22
        then: [reject]
      - id: r23
        when: length > 23 or contrast > 23 or steepness > 23 or mos > 23
        then: [reject]
      - id: r24
        when: length > 24 or contrast > 24 or steepness > 24 or mos > 24
        then: [reject]
      - id: r25
        when: length > 25 or contrast > 25 or steepness > 25 or mos > 25
        then: [reject]
      - id: r26
        when: length > 26 or contrast > 26 or steepness > 26 or mos > 26
        then: [reject]
      - id: r27
        when: length > 27 or contrast > 27 or steepness > 27 or mos > 27
        then: [reject]
      - id: r28
        when: length > 28 or contrast > 28 or steepness > 28 or mos > 28
        then: [reject]
      - id: r29
        when: length > 29 or contrast > 29 or steepness > 29 or mos > 29
        then: [reject]
      - id: r30
        when: length > 30 or contrast > 30 or steepness > 30 or mos > 30
        then: [reject]
      - id: r31
        when: length > 31 or contrast > 31 or steepness > 31 or mos > 31
        then: [reject]
      - id: r32
        when: length > 32 or contrast > 32 or steepness > 32 or mos > 32
        then: [reject]
      - id: r33
        when: length > 33 or contrast > 33 or steepness > 33 or mos > 33
        then: [reject]
      - id: r34
        when: length > 34 or contrast > 34 or steepness > 34 or mos > 34
        then: [reject]
      - id: r35
        when: length > 35 or contrast > 35 or steepness > 35 or mos > 35
        then: [reject]
      - id: r36
        when: length > 36 or contrast > 36 or steepness > 36 or mos > 36
        then: [reject]
      - id: r37
        when: length > 37 or contrast > 37 or steepness > 37 or mos > 37
        then: [reject]
      - id: r38
        when: length > 38 or contrast > 38 or steepness > 38 or mos > 38
        then: [reject]
      - id: r39
        when: length > 39 or contrast > 39 or steepness > 39 or mos > 39
        then: [reject]
      - id: r40
        when: length > 40 or contrast > 40 or steepness > 40 or mos > 40
        then: [reject]
      - id: r41
        when: length > 41 or contrast > 41 or steepness > 41 or mos > 41
        then: [reject]
      - id: r42
        when: length > 42 or contrast > 42 or steepness > 42 or mos > 42
        then: [reject]
      - id: r43
        when: length > 43 or contrast > 43 or steepness > 43 or mos > 43
        then: [reject]
      - id: r44
        when: length > 44 or contrast > 44 or steepness > 44 or mos > 44
        then: [reject]
      - id: r45
        when: length > 45 or contrast > 45 or steepness > 45 or mos > 45
        then: [reject]
      - id: r46
        when: length > 46 or contrast > 46 or steepness > 46 or mos > 46
        then: [reject]
      - id: r47
        when: length > 47 or contrast > 47 or steepness > 47 or mos > 47
        then: [reject]
      - id: r48
        when: length > 48 or contrast > 48 or steepness > 48 or mos > 48
        then: [reject]
      - id: r49
        when: length > 49 or contrast > 49 or steepness > 49 or mos > 49
        then: [reject]
      - id: r50
        when: length > 50 or contrast > 50 or steepness > 50 or mos > 50
        then: [reject]
      - id: r51
        when: length > 51 or contrast > 51 or steepness > 51 or mos > 51
        then: [reject]
      - id: r52
        when: length > 52 or contrast > 52 or steepness > 52 or mos > 52
        then: [reject]
      - id: r53
        when: length > 53 or contrast > 53 or steepness > 53 or mos > 53
        then: [reject]
      - id: r54
        when: length > 54 or contrast > 54 or steepness > 54 or mos > 54
        then: [reject]
      - id: r55
        when: length > 55 or contrast > 55 or steepness > 55 or mos > 55
        then: [reject]
      - id: r56
        when: length > 56 or contrast > 56 or steepness > 56 or mos > 56
        then: [reject]
      - id: r57
        when: length > 57 or contrast > 57 or steepness > 57 or mos > 57
        then: [reject]
      - id: r58
        when: length > 58 or contrast > 58 or steepness > 58 or mos > 58
        then: [reject]
      - id: r59
        when: length > 59 or contrast > 59 or steepness > 59 or mos > 59
        then: [reject]
      - id: r60
        when: length > 60 or contrast > 60 or steepness > 60 or mos > 60
        then: [reject]
      - id: r61
        when: length > 61 or contrast > 61 or steepness > 61 or mos > 61
        then: [reject]
      - id: r62
        when: length > 62 or contrast > 62 or steepness > 62 or mos > 62
        then: [reject]
      - id: r63
        when: length > 63 or contrast > 63 or steepness > 63 or mos > 63
        then: [reject]
      - id: r64
        when: length > 64 or contrast > 64 or steepness > 64 or mos > 64
        then: [reject]
      - id: r65
        when: length > 65 or contrast > 65 or steepness > 65 or mos > 65
        then: [reject]
      - id: r66
        when: length > 66 or contrast > 66 or steepness > 66 or mos > 66
        then: [reject]
      - id: r67
        when: length > 67 or contrast > 67 or steepness > 67 or mos > 67
        then: [reject]
      - id: r68
        when: length > 68 or contrast > 68 or steepness > 68 or mos > 68
        then: [reject]
      - id: r69
        when: length > 69 or contrast > 69 or steepness > 69 or mos > 69
        then: [reject]
      - id: r70
        when: length > 70 or contrast > 70 or steepness > 70 or mos > 70
        then: [reject]
      - id: r71
        when: length > 71 or contrast > 71 or steepness > 71 or mos > 71
        then: [reject]
      - id: r72
        when: length > 72 or contrast > 72 or steepness > 72 or mos > 72
        then: [reject]
      - id: r73
        when: length > 73 or contrast > 73 or steepness > 73 or mos > 73
        then: [reject]
      - id: r74
        when: length > 74 or contrast > 74 or steepness > 74 or mos > 74
        then: [reject]
      - id: r75
        when: length > 75 or contrast > 75 or steepness > 75 or mos > 75
        then: [reject]
      - id: r76
        when: length > 76 or contrast > 76 or steepness > 76 or mos > 76
        then: [reject]
      - id: r77
        when: length > 77 or contrast > 77 or steepness > 77 or mos > 77
        then: [reject]
      - id: r78
        when: length > 78 or contrast > 78 or steepness > 78 or mos > 78
        then: [reject]
      - id: r79
        when: length > 79 or contrast > 79 or steepness > 79 or mos > 79
        then: [reject]
      - id: r80
        when: length > 80 or contrast > 80 or steepness > 80 or mos > 80
        then: [reject]
      - id: r81
        when: length > 81 or contrast > 81 or steepness > 81 or mos > 81
        then: [reject]
      - id: r82
        when: length > 82 or contrast > 82 or steepness > 82 or mos > 82
        then: [reject]
      - id: r83
        when: length > 83 or contrast > 83 or steepness > 83 or mos > 83
        then: [reject]
      - id: r84
        when: length > 84 or contrast > 84 or steepness > 84 or mos > 84
        then: [reject]
      - id: r85
        when: length > 85 or contrast > 85 or steepness > 85 or mos > 85
        then: [reject]
      - id: r86
        when: length > 86 or contrast > 86 or steepness > 86 or mos > 86
        then: [reject]
      - id: r87
        when: length > 87 or contrast > 87 or steepness > 87 or mos > 87
        then: [reject]
      - id: r88
        when: length > 88 or contrast > 88 or steepness > 88 or mos > 88
        then: [reject]
      - id: r89
        when: length > 89 or contrast > 89 or steepness > 89 or mos > 89
        then: [reject]
      - id: r90
        when: length > 90 or contrast > 90 or steepness > 90 or mos > 90
        then: [reject]
      - id: r91
        when: length > 91 or contrast > 91 or steepness > 91 or mos > 91
        then: [reject]
      - id: r92
        when: length > 92 or contrast > 92 or steepness > 92 or mos > 92
        then: [reject]
      - id: r93
        when: length > 93 or contrast > 93 or steepness > 93 or mos > 93
        then: [reject]
      - id: r94
        when: length > 94 or contrast > 94 or steepness > 94 or mos > 94
        then: [reject]
      - id: r95
        when: length > 95 or contrast > 95 or steepness > 95 or mos > 95
        then: [reject]
      - id: r96
        when: length > 96 or contrast > 96 or steepness > 96 or mos > 96
        then: [reject]
      - id: r97
        when: length > 97 or contrast > 97 or steepness > 97 or mos > 97
        then: [reject]
      - id: r98
        when: length > 98 or contrast > 98 or steepness > 98 or mos > 98
        then: [reject]
      - id: r99
        when: length > 99 or contrast > 99 or steepness > 99 or mos > 99
        then: [reject]
      - id: r100
        when: length > 100 or contrast > 100 or steepness > 100 or mos > 100
        then: [reject]
      - id: r101
        when: length > 101 or contrast > 101 or steepness > 101 or mos > 101
        then: [reject]
      - id: r102
        when: length > 102 or contrast > 102 or steepness > 102 or mos > 102
        then: [reject]
      - id: r103
        when: length > 103 or contrast > 103 or steepness > 103 or mos > 103
        then: [reject]
      - id: r104
        when: length > 104 or contrast > 104 or steepness > 104 or mos > 104
        then: [reject]
      - id: r105
        when: length > 105 or contrast > 105 or steepness > 105 or mos > 105
        then: [reject]
      - id: r106
        when: length > 106 or contrast > 106 or steepness > 106 or mos > 106
        then: [reject]
      - id: r107
        when: length > 107 or contrast > 107 or steepness > 107 or mos > 107
        then: [reject]
      - id: r108
        when: length > 108 or contrast > 108 or steepness > 108 or mos > 108
        then: [reject]
      - id: r109
        when: length > 109 or contrast > 109 or steepness > 109 or mos > 109
        then: [reject]
      - id: r110
        when: length > 110 or contrast > 110 or steepness > 110 or mos > 110
        then: [reject]
      - id: r111
        when: length > 111 or contrast > 111 or steepness > 111 or mos > 111
        then: [reject]
      - id: r112
        when: length > 112 or contrast > 112 or steepness > 112 or mos > 112
        then: [reject]
      - id: r113
        when: length > 113 or contrast > 113 or steepness > 113 or mos > 113
        then: [reject]
      - id: r114
        when: length > 114 or contrast > 114 or steepness > 114 or mos > 114
        then: [reject]
      - id: r115
        when: length > 115 or contrast > 115 or steepness > 115 or mos > 115
        then: [reject]
      - id: r116
        when: length > 116 or contrast > 116 or steepness > 116 or mos > 116
        then: [reject]
      - id: r117
        when: length > 117 or contrast > 117 or steepness > 117 or mos > 117
        then: [reject]
      - id: r118
        when: length > 118 or contrast > 118 or steepness > 118 or mos > 118
        then: [reject]
      - id: r119
        when: length > 119 or contrast > 119 or steepness > 119 or mos > 119
        then: [reject]
      - id: r120
        when: length > 120 or contrast > 120 or steepness > 120 or mos > 120
        then: [reject]
      - id: r121
        when: length > 121 or contrast > 121 or steepness > 121 or mos > 121
        then: [reject]
      - id: r122
        when: length > 122 or contrast > 122 or steepness > 122 or mos > 122
        then: [reject]
      - id: r123
        when: length > 123 or contrast > 123 or steepness > 123 or mos > 123
        then: [reject]
      - id: r124
        when: length > 124 or contrast > 124 or steepness > 124 or mos > 124
        then: [reject]
      - id: r125
        when: length > 125 or contrast > 125 or steepness > 125 or mos > 125
        then: [reject]
      - id: r126
        when: length > 126 or contrast > 126 or steepness > 126 or mos > 126
        then: [reject]
      - id: r127
        when: length > 127 or contrast > 127 or steepness > 127 or mos > 127
        then: [reject]
