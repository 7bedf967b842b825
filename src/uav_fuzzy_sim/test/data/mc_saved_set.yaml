format: uav_fuzzy_nav encounter set v1
seed: 21
own_speed_m_s: 2.0
duration_s: 45.0
fields:
- - name: f0_o0
    vertices:
    - - 63.988054791918216
      - -9.43120621394421
    - - 65.99472622540605
      - -7.292173526708094
    - - 63.85569353816993
      - -5.285502093220259
    - - 61.8490221046821
      - -7.424534780456375
  - name: f0_o1
    vertices:
    - - 63.62645407429714
      - -8.43479903219808
    - - 65.39885875271865
      - -6.276902838470686
    - - 63.24096255899126
      - -4.504498160049172
    - - 61.46855788056975
      - -6.662394353776566
  - name: f0_o2
    vertices:
    - - 72.74290222029117
      - 4.333376785814384
    - - 74.03805045902078
      - 6.087848177559954
    - - 72.28357906727521
      - 7.382996416289558
    - - 70.9884308285456
      - 5.628525024543987
  - name: f0_o3
    vertices:
    - - 13.836236811685364
      - -8.535010104837838
    - - 16.250961612323163
      - -7.409009049361412
    - - 15.124960556846737
      - -4.994284248723612
    - - 12.710235756208938
      - -6.1202853042000385
- - name: f1_o0
    vertices:
    - - 28.583675246910538
      - -9.602684183661152
    - - 31.106719618993736
      - -8.493096321725748
    - - 29.997131757058334
      - -5.970051949642548
    - - 27.474087384975135
      - -7.079639811577952
  - name: f1_o1
    vertices:
    - - 51.012715978534466
      - -13.578113903803528
    - - 53.2925700078038
      - -12.549611654897413
    - - 52.26406775889769
      - -10.269757625628072
    - - 49.98421372962835
      - -11.298259874534187
  - name: f1_o2
    vertices:
    - - 76.77904537211084
      - -11.615761597583242
    - - 78.42197293782719
      - -9.970030933808808
    - - 76.77624227405276
      - -8.32710336809246
    - - 75.13331470833641
      - -9.972834031866896
  - name: f1_o3
    vertices:
    - - 35.14722496082344
      - 10.199043777159934
    - - 35.542116820759986
      - 12.170581575199549
    - - 33.57057902272037
      - 12.565473435136093
    - - 33.17568716278383
      - 10.593935637096479
encounters:
- kind: crossing
  field: 1
  intruders:
  - angle_deg: 112.94442606232673
    speed_ratio: 0.9413944990194535
    miss_m: 0.7493597473750424
    t_cpa_s: 15.378227315486567
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 1.9393613632551947
    speed_ratio: 1.1560873517444037
    miss_m: -0.606427694645177
    t_cpa_s: 21.41089412761579
- kind: crossing
  field: 0
  intruders:
  - angle_deg: 99.74187339044556
    speed_ratio: 0.9403019037015443
    miss_m: 0.38539238711812995
    t_cpa_s: 29.09403719504045
- kind: converging
  field: 0
  intruders:
  - angle_deg: 202.86663368485435
    speed_ratio: 0.5002645039804519
    miss_m: -0.4976634324446998
    t_cpa_s: 15.449769143239509
- kind: crossing
  field: 1
  intruders:
  - angle_deg: 82.8445817030151
    speed_ratio: 0.7602558703783139
    miss_m: 1.0727562711629353
    t_cpa_s: 24.000384638964285
- kind: converging
  field: 1
  intruders:
  - angle_deg: 333.81756507445675
    speed_ratio: 0.9722354947123436
    miss_m: -1.973859719148896
    t_cpa_s: 18.060796392932062
- kind: crossing
  field: 0
  intruders:
  - angle_deg: 274.4822898088772
    speed_ratio: 1.261268444044751
    miss_m: 0.3557007404041661
    t_cpa_s: 29.575399613496465
- kind: head_on
  field: 1
  intruders:
  - angle_deg: 173.38509199181848
    speed_ratio: 1.1063863406650944
    miss_m: 0.3502651169255646
    t_cpa_s: 27.10062565395453
- kind: crossing
  field: 1
  intruders:
  - angle_deg: 265.2961380558394
    speed_ratio: 0.930195029274833
    miss_m: -1.7673152254040096
    t_cpa_s: 18.23866433502804
- kind: converging
  field: 0
  intruders:
  - angle_deg: 26.51422600792
    speed_ratio: 0.6910284634339845
    miss_m: 1.0586264890330415
    t_cpa_s: 29.56804173983427
- kind: converging
  field: 0
  intruders:
  - angle_deg: 55.18787945794933
    speed_ratio: 1.2846555479607566
    miss_m: 0.5381152851547193
    t_cpa_s: 19.667441760483868
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 9.124429036028129
    speed_ratio: 0.6871234814425762
    miss_m: 1.800705721207946
    t_cpa_s: 25.358130980113636
- kind: head_on
  field: 1
  intruders:
  - angle_deg: 168.6300800959551
    speed_ratio: 1.2237790641901554
    miss_m: -1.251416023168849
    t_cpa_s: 18.92597558235001
- kind: crossing
  field: 0
  intruders:
  - angle_deg: 287.23266699556575
    speed_ratio: 0.997408200360838
    miss_m: -0.3001927466255849
    t_cpa_s: 19.381927564222877
- kind: overtaking
  field: 1
  intruders:
  - angle_deg: 345.453097924746
    speed_ratio: 1.0522077399493792
    miss_m: 1.4598692473219512
    t_cpa_s: 15.957304950564774
- kind: head_on
  field: 1
  intruders:
  - angle_deg: 169.05585071435596
    speed_ratio: 0.8839895621601956
    miss_m: 1.777040959327811
    t_cpa_s: 19.409145217490643
- kind: converging
  field: 1
  intruders:
  - angle_deg: 314.50300938471884
    speed_ratio: 0.7029909668354104
    miss_m: 0.7410455656740491
    t_cpa_s: 21.15347437662536
- kind: overtaking
  field: 1
  intruders:
  - angle_deg: 9.813198602416414
    speed_ratio: 0.6697522301212615
    miss_m: -0.5888785352367436
    t_cpa_s: 15.406885686580434
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 5.652694809133937
    speed_ratio: 1.14148807094393
    miss_m: 0.9755402930948907
    t_cpa_s: 15.176026956063184
- kind: converging
  field: 0
  intruders:
  - angle_deg: 223.812438659991
    speed_ratio: 0.776136030743514
    miss_m: -0.18281410124267472
    t_cpa_s: 15.156105902576178
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 3.0182159505127686
    speed_ratio: 0.5142182188970182
    miss_m: 0.1383556077813588
    t_cpa_s: 28.20186198430077
- kind: head_on
  field: 0
  intruders:
  - angle_deg: 192.39176571053642
    speed_ratio: 0.6926339669766118
    miss_m: 0.7091447522517802
    t_cpa_s: 21.222865100586745
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 9.965105922220104
    speed_ratio: 1.4212007449594775
    miss_m: 1.7201229678820633
    t_cpa_s: 28.747570032554396
- kind: converging
  field: 0
  intruders:
  - angle_deg: 164.31287573835596
    speed_ratio: 1.211707034154272
    miss_m: -1.9646025030923817
    t_cpa_s: 22.19656846145452
- kind: converging
  field: 1
  intruders:
  - angle_deg: 34.407317061756274
    speed_ratio: 1.0802595050548636
    miss_m: 0.799379855745808
    t_cpa_s: 23.38639713166412
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 353.86503147166104
    speed_ratio: 0.9016283706208248
    miss_m: 1.6582680307899764
    t_cpa_s: 20.578213030539406
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 11.082652720357636
    speed_ratio: 1.3179234743859531
    miss_m: -0.502666181638384
    t_cpa_s: 26.70265225774855
- kind: head_on
  field: 0
  intruders:
  - angle_deg: 192.57001763831312
    speed_ratio: 0.7631850135256454
    miss_m: -1.0526609932814495
    t_cpa_s: 20.147794434193806
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 8.18399889817736
    speed_ratio: 1.133071261826646
    miss_m: 0.27904139557138974
    t_cpa_s: 27.116496321676735
- kind: overtaking
  field: 1
  intruders:
  - angle_deg: 6.595149316188927
    speed_ratio: 0.5120041563942246
    miss_m: -1.879871174708661
    t_cpa_s: 20.87342889891752
- kind: crossing
  field: 0
  intruders:
  - angle_deg: 256.5945370769259
    speed_ratio: 1.1456839072103464
    miss_m: 1.2197887772752107
    t_cpa_s: 16.907552567273584
- kind: converging
  field: 0
  intruders:
  - angle_deg: 51.54432994849424
    speed_ratio: 1.4725589036518794
    miss_m: -0.047571798987553926
    t_cpa_s: 21.262266662300334
- kind: overtaking
  field: 0
  intruders:
  - angle_deg: 14.952263394072833
    speed_ratio: 1.2083802639039507
    miss_m: 0.6543737642506282
    t_cpa_s: 15.438362242575142
- kind: head_on
  field: 0
  intruders:
  - angle_deg: 173.42128321326888
    speed_ratio: 0.5767382233093351
    miss_m: 1.1185325108429462
    t_cpa_s: 20.810258659669724
- kind: crossing
  field: 0
  intruders:
  - angle_deg: 246.78082056699614
    speed_ratio: 1.09151126172779
    miss_m: -1.9215678325551675
    t_cpa_s: 20.8042372565549
- kind: head_on
  field: 0
  intruders:
  - angle_deg: 187.4315210947154
    speed_ratio: 0.8167944452004899
    miss_m: -1.2412294505049073
    t_cpa_s: 25.613525299902655
- kind: crossing
  field: 1
  intruders:
  - angle_deg: 261.39358080369834
    speed_ratio: 1.4196957557292782
    miss_m: -0.3293376056827584
    t_cpa_s: 29.982471989353044
- kind: overtaking
  field: 1
  intruders:
  - angle_deg: 347.32186962169874
    speed_ratio: 0.518110144238404
    miss_m: 0.4394501011023446
    t_cpa_s: 17.33275088577393
- kind: crossing
  field: 1
  intruders:
  - angle_deg: 94.06195116604016
    speed_ratio: 0.5118768195177934
    miss_m: -0.5337497890813698
    t_cpa_s: 24.139523262413647
- kind: crossing
  field: 1
  intruders:
  - angle_deg: 88.34749295631394
    speed_ratio: 0.5962027610878745
    miss_m: -0.8871961016917989
    t_cpa_s: 27.55846347134026
